//! Light selection in proportion to emitted power.

use super::{Light, SceneSphere};
use crate::texture::Texture;
use covray_math::distrib::Distribution1D;

/// Chooses a light for next-event estimation with probability proportional to its power.
#[derive(Clone, Debug)]
pub struct LightSampler {
    dist: Option<Distribution1D>,
}

impl LightSampler {
    /// Builds from the scene's lights.
    pub fn new(lights: &[Light], sphere: &SceneSphere, textures: &[Texture]) -> Self {
        if lights.is_empty() {
            return LightSampler { dist: None };
        }
        let mut power: Vec<f32> = lights.iter().map(|l| l.power(sphere, textures)).collect();
        // A light whose power estimate is zero (e.g. a texture black at its centroid) keeps a
        // small share so it is never impossible to sample.
        let max = power.iter().cloned().fold(0.0f32, f32::max);
        for p in &mut power {
            if !(*p > 0.0) {
                *p = if max > 0.0 { max * 1e-3 } else { 1.0 };
            }
        }
        LightSampler { dist: Some(Distribution1D::new(&power)) }
    }

    /// Chooses a light: (index, probability).
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        let d = self.dist.as_ref()?;
        let (i, p, _) = d.sample_discrete(u);
        Some((i, p))
    }

    /// Probability of choosing light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.dist.as_ref().map_or(0.0, |d| d.discrete_pdf(i))
    }
}
