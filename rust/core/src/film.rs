//! The film: per-pixel f64 accumulation of beauty and the AOVs, developed into float images.
//!
//! A pixel stores sums, not means (Σ w L, Σ w L², Σ w, …), so films rendered from disjoint
//! sample ranges merge exactly ([`Film::merge`]), whatever machine rendered them.

use covray_math::{Rgb, Vec3A};

/// What one camera sample contributes to its pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleValue {
    /// Radiance (beauty).
    pub l: Rgb,
    /// Albedo of the first non-specular surface (denoiser albedo).
    pub albedo: Rgb,
    /// World shading normal at the first hit (zero on a miss).
    pub normal: Vec3A,
    /// Distance along the view axis to the first hit (0 on a miss).
    pub depth: f32,
    /// 1 where the camera ray hit geometry.
    pub alpha: f32,
    /// What the footprint tracker saw (integrators that filter only).
    pub fp: FootprintSample,
}

/// One sample's footprint record (DESIGN.md §4, docs/aovs.md).
#[derive(Clone, Copy, Debug, Default)]
pub struct FootprintSample {
    /// Footprint at the first hit: 1σ semi-axes (major, minor) in scene units and the major
    /// axis' doubled angle from the tangent t₁ as (cos 2θ, sin 2θ) (orientations average as
    /// doubled-angle vectors); `None` on a miss.
    pub first: Option<[f32; 4]>,
    /// The same at the first vertex after a non-specular bounce.
    pub indirect: Option<[f32; 4]>,
    /// log₂ of the 2σ footprint (minor axis, the mip level a filter would read) in texels of
    /// the material's main texture at the first hit, and major/minor there.
    pub texels_first: Option<[f32; 2]>,
    /// log₂ texel footprint at the first indirect vertex.
    pub texels_indirect: Option<f32>,
    /// Vertices of the path where prefiltering changed a lookup.
    pub filtered: u32,
}

/// Accumulated sums for one pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSums {
    /// Σ w.
    pub w: f64,
    /// Number of samples.
    pub n: u32,
    /// Σ w L.
    pub l: [f64; 3],
    /// Σ w L².
    pub l2: [f64; 3],
    /// Σ w albedo.
    pub albedo: [f64; 3],
    /// Σ w normal.
    pub normal: [f64; 3],
    /// Σ w depth.
    pub depth: f64,
    /// Σ w alpha.
    pub alpha: f64,
}

impl PixelSums {
    /// Adds one sample with filter weight `w`.
    #[inline]
    pub fn add(&mut self, s: &SampleValue, w: f32) {
        let w = w as f64;
        self.w += w;
        self.n += 1;
        for c in 0..3 {
            let l = s.l[c] as f64;
            self.l[c] += w * l;
            self.l2[c] += w * l * l;
            self.albedo[c] += w * s.albedo[c] as f64;
            self.normal[c] += w * s.normal[c] as f64;
        }
        self.depth += w * s.depth as f64;
        self.alpha += w * s.alpha as f64;
    }

    /// Adds the sums of another accumulation of the same pixel.
    pub fn merge_from(&mut self, o: &PixelSums) {
        self.w += o.w;
        self.n = self.n.saturating_add(o.n);
        for c in 0..3 {
            self.l[c] += o.l[c];
            self.l2[c] += o.l2[c];
            self.albedo[c] += o.albedo[c];
            self.normal[c] += o.normal[c];
        }
        self.depth += o.depth;
        self.alpha += o.alpha;
    }
}

/// Accumulated footprint records of one pixel: each quantity is averaged over the samples
/// that have it (angles through their doubled-angle vectors, so 0 and π agree).
#[derive(Clone, Copy, Debug, Default)]
pub struct FootprintSums {
    /// Σ w, Σ w major, Σ w minor, Σ w cos 2θ, Σ w sin 2θ at the first hit.
    pub first: [f64; 5],
    /// The same at the first indirect vertex.
    pub indirect: [f64; 5],
    /// Σ w, Σ w lod, Σ w aniso at the first hit.
    pub texels_first: [f64; 3],
    /// Σ w, Σ w lod at the first indirect vertex.
    pub texels_indirect: [f64; 2],
    /// Σ w, Σ w filtered vertices.
    pub filtered: [f64; 2],
}

impl FootprintSums {
    /// Adds one sample with filter weight `w`.
    #[inline]
    pub fn add(&mut self, s: &FootprintSample, w: f32) {
        let w = w as f64;
        let ellipse = |acc: &mut [f64; 5], e: &[f32; 4]| {
            acc[0] += w;
            acc[1] += w * e[0] as f64;
            acc[2] += w * e[1] as f64;
            acc[3] += w * e[2] as f64;
            acc[4] += w * e[3] as f64;
        };
        if let Some(e) = &s.first {
            ellipse(&mut self.first, e);
        }
        if let Some(e) = &s.indirect {
            ellipse(&mut self.indirect, e);
        }
        if let Some(t) = &s.texels_first {
            self.texels_first[0] += w;
            self.texels_first[1] += w * t[0] as f64;
            self.texels_first[2] += w * t[1] as f64;
        }
        if let Some(t) = s.texels_indirect {
            self.texels_indirect[0] += w;
            self.texels_indirect[1] += w * t as f64;
        }
        self.filtered[0] += w;
        self.filtered[1] += w * s.filtered as f64;
    }

    /// Adds another accumulation of the same pixel.
    pub fn merge_from(&mut self, o: &FootprintSums) {
        let add = |a: &mut [f64], b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.first, &o.first);
        add(&mut self.indirect, &o.indirect);
        add(&mut self.texels_first, &o.texels_first);
        add(&mut self.texels_indirect, &o.texels_indirect);
        add(&mut self.filtered, &o.filtered);
    }
}

/// The film of one render: the full image, of which the crop window is rendered.
#[derive(Clone, Debug)]
pub struct Film {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Row-major pixel sums, row 0 at the top.
    pub pixels: Vec<PixelSums>,
    /// Row-major footprint sums, present when the integrator tracks footprints.
    pub footprints: Option<Vec<FootprintSums>>,
    /// Light-tracing splats (bidirectional integrators): row-major Σ of filter-weighted
    /// contributions that light subpaths deposited on the image, and how many light subpaths
    /// were traced. They merge by addition, exactly like [`PixelSums`].
    pub splats: Option<SplatSums>,
}

/// The splat buffer of bidirectional integrators (light tracing to the camera, the t = 1
/// strategy): each light subpath adds its contribution, weighted by the normalized pixel
/// filter, to every pixel whose filter covers the raster point it reached. A pixel then
/// develops to `sums/w + splats · (W·H) / light_paths`; with one light subpath per camera
/// sample over the whole image that is `sums/w + splats/spp`.
#[derive(Clone, Debug)]
pub struct SplatSums {
    /// Row-major Σ filter · contribution.
    pub l: Vec<[f64; 3]>,
    /// Light subpaths traced (over the whole render, every pixel's samples).
    pub light_paths: u64,
}

/// A developed image: named layers of float channels, row-major, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Layer {
    /// Layer name (`beauty`, `albedo`, …; DESIGN.md §4).
    pub name: &'static str,
    /// Channel names (`R G B A`, `X Y Z`, …).
    pub channels: &'static [&'static str],
    /// Interleaved values, `channels.len()` per pixel.
    pub data: Vec<f32>,
}

impl Film {
    /// An empty film.
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            pixels: vec![PixelSums::default(); (width * height) as usize],
            footprints: None,
            splats: None,
        }
    }

    /// Makes room for light-tracing splats (once; idempotent).
    pub fn enable_splats(&mut self) {
        if self.splats.is_none() {
            self.splats = Some(SplatSums { l: vec![[0.0; 3]; self.pixels.len()], light_paths: 0 });
        }
    }

    /// Deposits light-tracing contribution `l` that reached raster point `p` into every pixel
    /// whose filter covers it, weighted by the normalized filter (∫ f = 1 over the raster
    /// plane) centred on the pixel. Pixels outside `window` ([x0, y0, x1, y1]) are skipped.
    pub fn splat(
        &mut self,
        p: covray_math::Vec2,
        l: Rgb,
        filter: &crate::camera::PixelFilter,
        window: [u32; 4],
    ) {
        self.enable_splats();
        let r = filter.radius();
        let x0 = ((p.x - 0.5 - r).ceil().max(window[0] as f32)) as i64;
        let x1 = ((p.x - 0.5 + r).floor().min(window[2] as f32 - 1.0)) as i64;
        let y0 = ((p.y - 0.5 - r).ceil().max(window[1] as f32)) as i64;
        let y1 = ((p.y - 0.5 + r).floor().min(window[3] as f32 - 1.0)) as i64;
        let Some(sp) = self.splats.as_mut() else { return };
        for y in y0..=y1 {
            for x in x0..=x1 {
                let dx = p.x - (x as f32 + 0.5);
                let dy = p.y - (y as f32 + 0.5);
                let f = filter_value(filter, dx, dy);
                if f > 0.0 {
                    let px = &mut sp.l[(y as u32 * self.width + x as u32) as usize];
                    for c in 0..3 {
                        px[c] += (f * l[c]) as f64;
                    }
                }
            }
        }
    }

    /// Makes room for footprint sums (once; idempotent).
    pub fn enable_footprints(&mut self) {
        if self.footprints.is_none() {
            self.footprints = Some(vec![FootprintSums::default(); self.pixels.len()]);
        }
    }

    /// Adds the sums of another film of the same size (e.g. another sample range).
    pub fn merge(&mut self, other: &Film) {
        assert_eq!((self.width, self.height), (other.width, other.height), "film sizes differ");
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            a.merge_from(b);
        }
        if let Some(os) = &other.splats {
            self.enable_splats();
            if let Some(sp) = &mut self.splats {
                for (a, b) in sp.l.iter_mut().zip(&os.l) {
                    for c in 0..3 {
                        a[c] += b[c];
                    }
                }
                sp.light_paths += os.light_paths;
            }
        }
        if let Some(of) = &other.footprints {
            self.enable_footprints();
            if let Some(f) = &mut self.footprints {
                for (a, b) in f.iter_mut().zip(of) {
                    a.merge_from(b);
                }
            }
        }
    }

    /// Beauty (RGBA), albedo, normal, depth and per-sample variance of beauty.
    pub fn develop(&self) -> Vec<Layer> {
        // The f64 sums go to f32 saturated: within the SceneDesc's radiance bound
        // (covray_scene::MAX_RADIANCE) nothing reaches f32::MAX, and nothing out of range may
        // become an infinity in the image.
        let saturate = |x: f64| x.clamp(-f32::MAX as f64, f32::MAX as f64) as f32;
        let n = self.pixels.len();
        let mut beauty = Vec::with_capacity(n * 4);
        let mut albedo = Vec::with_capacity(n * 3);
        let mut normal = Vec::with_capacity(n * 3);
        let mut depth = Vec::with_capacity(n);
        let mut variance = Vec::with_capacity(n * 3);
        // Splats develop per light subpath: W·H / light_paths is 1/spp for a full frame.
        let splat_scale = match &self.splats {
            Some(sp) if sp.light_paths > 0 => {
                (self.width as f64 * self.height as f64) / sp.light_paths as f64
            }
            _ => 0.0,
        };
        for (i, p) in self.pixels.iter().enumerate() {
            let inv = if p.w > 0.0 { 1.0 / p.w } else { 0.0 };
            let splat = self.splats.as_ref().map_or([0.0; 3], |sp| sp.l[i]);
            for c in 0..3 {
                let mean = p.l[c] * inv;
                beauty.push(saturate(mean + splat[c] * splat_scale));
                albedo.push((p.albedo[c] * inv) as f32);
                normal.push((p.normal[c] * inv) as f32);
                // Unbiased sample variance of L (weighted; exact for unit weights).
                let var = if p.n > 1 {
                    ((p.l2[c] * inv - mean * mean) * p.n as f64 / (p.n - 1) as f64).max(0.0)
                } else {
                    0.0
                };
                variance.push(saturate(var));
            }
            beauty.push((p.alpha * inv) as f32);
            depth.push((p.depth * inv) as f32);
        }
        let mut layers = vec![
            Layer { name: "beauty", channels: &["R", "G", "B", "A"], data: beauty },
            Layer { name: "albedo", channels: &["R", "G", "B"], data: albedo },
            Layer { name: "normal", channels: &["X", "Y", "Z"], data: normal },
            Layer { name: "depth", channels: &["Z"], data: depth },
            Layer { name: "variance", channels: &["R", "G", "B"], data: variance },
        ];
        if let Some(f) = &self.footprints {
            layers.extend(develop_footprints(f));
        }
        layers
    }
}

/// The pixel filter normalized to unit integral over the raster plane, at offset (dx, dy)
/// from a pixel centre: the weight a splat gets, matching what importance-sampled camera
/// samples estimate (`PixelFilter::sample` weights by the same normalized f over its pdf).
pub fn filter_value(filter: &crate::camera::PixelFilter, dx: f32, dy: f32) -> f32 {
    use crate::camera::PixelFilter;
    match filter {
        PixelFilter::Box { radius } => {
            if dx.abs() <= *radius && dy.abs() <= *radius {
                1.0 / (4.0 * radius * radius)
            } else {
                0.0
            }
        }
        PixelFilter::Gaussian { radius, sigma, dist } => {
            if dx.abs() > *radius || dy.abs() > *radius {
                return 0.0;
            }
            let g = |x: f32| {
                let e = |x: f32| (-(x * x) / (2.0 * sigma * sigma)).exp();
                (e(x) - e(*radius)).max(0.0)
            };
            let norm = (2.0 * *radius * dist.integral() as f32).powi(2);
            g(dx) * g(dy) / norm
        }
    }
}

/// The footprint passes of DESIGN.md §4 (meanings in docs/aovs.md). Pixels without any
/// sample carrying a quantity develop to 0.
fn develop_footprints(f: &[FootprintSums]) -> Vec<Layer> {
    let n = f.len();
    let mut fp0 = Vec::with_capacity(n * 3);
    let mut fp1 = Vec::with_capacity(n * 3);
    let mut tex = Vec::with_capacity(n * 3);
    let mut depth = Vec::with_capacity(n);
    let mean = |s: f64, w: f64| if w > 0.0 { (s / w) as f32 } else { 0.0 };
    let ellipse = |out: &mut Vec<f32>, a: &[f64; 5]| {
        out.push(mean(a[1], a[0]));
        out.push(mean(a[2], a[0]));
        out.push(if a[0] > 0.0 { (0.5 * a[4].atan2(a[3])) as f32 } else { 0.0 });
    };
    for p in f {
        ellipse(&mut fp0, &p.first);
        ellipse(&mut fp1, &p.indirect);
        tex.push(mean(p.texels_first[1], p.texels_first[0]));
        tex.push(mean(p.texels_indirect[1], p.texels_indirect[0]));
        tex.push(mean(p.texels_first[2], p.texels_first[0]));
        depth.push(mean(p.filtered[1], p.filtered[0]));
    }
    vec![
        Layer { name: "footprint0", channels: &["major", "minor", "angle"], data: fp0 },
        Layer { name: "footprint1", channels: &["major", "minor", "angle"], data: fp1 },
        Layer { name: "footprint_texels", channels: &["lod0", "lod1", "aniso"], data: tex },
        Layer { name: "filtered_depth", channels: &["X"], data: depth },
    ]
}

impl Film {
    /// The sums of pixel (x, y) and its footprint sums, if tracked.
    pub fn pixel(&self, x: u32, y: u32) -> (&PixelSums, Option<&FootprintSums>) {
        let i = (y * self.width + x) as usize;
        (&self.pixels[i], self.footprints.as_ref().map(|f| &f[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn develop_gives_means_and_sample_variance_and_merge_is_exact() {
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        let vals = [1.0f32, 2.0, 3.0, 6.0];
        for (k, v) in vals.iter().enumerate() {
            let s = SampleValue { l: Rgb::splat(*v), alpha: 1.0, ..Default::default() };
            if k < 2 { a.pixels[0].add(&s, 1.0) } else { b.pixels[0].add(&s, 1.0) }
        }
        a.merge(&b);
        let layers = a.develop();
        let beauty = &layers[0].data;
        assert_eq!(beauty[0], 3.0);
        assert_eq!(beauty[3], 1.0);
        // Sample variance of {1,2,3,6} is 14/3.
        assert!((layers[4].data[0] - 14.0 / 3.0).abs() < 1e-5);
        // The empty pixel develops to zero, not NaN.
        assert_eq!(beauty[4], 0.0);
    }
}
