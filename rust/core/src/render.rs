//! The render loop: tiles over a rayon pool, deterministic sampling, progress, cancellation
//! and statistics.
//!
//! The image is cut into 16×16 tiles; each tile renders a range of sample indices for its
//! pixels. Samples depend only on (pixel, index, seed), so the result is the same for any
//! thread count or tile order. A sample whose radiance is NaN, infinite or negative never
//! reaches the film: it is replaced by zero and counted.

use crate::film::{Film, FootprintSums, PixelSums, SampleValue};
use crate::integrator::bdpt::cov::{NoCov, SubpathTracer};
use crate::integrator::bdpt::{self, StartCov, lens::CameraModel};
use crate::integrator::footprint::{CovarianceTracer, Footprints, NoFootprint, RayDifferentials};
use crate::integrator::{Counters, FootprintSource, path};
use crate::sampler::Sampler;
use crate::scene::Scene;
use covray_math::{Rgb, Vec2};
use covray_scene::IntegratorKind;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

const TILE: u32 = 16;

/// Render-time options (scene settings hold the defaults).
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// Samples per pixel; `None` uses the scene's sampler setting.
    pub spp: Option<u32>,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    /// Seed; `None` uses the scene's.
    pub seed: Option<u64>,
}

/// Receives progress from worker threads and can ask the render to stop.
pub trait Progress: Sync {
    /// Fraction done in [0, 1]; called after every tile.
    fn update(&self, _fraction: f64) {}
    /// Polled before every tile and every pixel: return true to stop early (a tile cut short
    /// contributes nothing, so a cancelled film holds whole tiles only).
    fn cancelled(&self) -> bool {
        false
    }
}

/// A [`Progress`] that only reports nothing and never cancels.
pub struct NoProgress;
impl Progress for NoProgress {}

/// A [`Progress`] holding a cancellation flag another thread may set.
#[derive(Default)]
pub struct CancelFlag(pub AtomicBool);
impl Progress for CancelFlag {
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// What a render did.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    /// Wall-clock seconds of sampling (scene build excluded).
    pub seconds: f64,
    /// Camera samples taken.
    pub samples: u64,
    /// Ray counts and rejected samples.
    pub counters: Counters,
    /// Worker threads used.
    pub threads: usize,
    /// True when the render stopped early on request.
    pub cancelled: bool,
}

impl RenderStats {
    /// Camera samples per second.
    pub fn samples_per_second(&self) -> f64 {
        if self.seconds > 0.0 { self.samples as f64 / self.seconds } else { 0.0 }
    }
}

/// Why a render could not start.
#[derive(Debug)]
pub struct RenderError(pub String);

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RenderError {}

struct Tile {
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

fn tiles(scene: &Scene) -> Vec<Tile> {
    let (w, h) = (scene.film.width, scene.film.height);
    let [cx0, cy0, cx1, cy1] = scene.film.crop.unwrap_or([0, 0, w, h]);
    let mut out = Vec::new();
    let mut y = cy0;
    while y < cy1 {
        let mut x = cx0;
        while x < cx1 {
            out.push(Tile { x0: x, y0: y, x1: (x + TILE).min(cx1), y1: (y + TILE).min(cy1) });
            x += TILE;
        }
        y += TILE;
    }
    out
}

/// A tile's sums, or `None` when the render was cancelled while it ran.
type TileSums = Option<(Vec<PixelSums>, Option<Vec<FootprintSums>>)>;

/// Renders samples `[first, first + count)` of every pixel of one tile; `stop` is polled
/// before each pixel, so a cancel takes effect within one pixel's samples, not a whole tile's.
#[allow(clippy::too_many_arguments)]
fn render_tile(
    scene: &Scene,
    t: &Tile,
    first: u32,
    count: u32,
    spp: u32,
    seed: u64,
    c: &mut Counters,
    stop: &dyn Fn() -> bool,
) -> TileSums {
    match scene.plan.source {
        FootprintSource::None => render_tile_with::<NoFootprint>(scene, t, first, count, spp, seed, c, stop),
        FootprintSource::RayDifferentials => {
            render_tile_with::<RayDifferentials>(scene, t, first, count, spp, seed, c, stop)
        }
        FootprintSource::Covariance => {
            render_tile_with::<CovarianceTracer>(scene, t, first, count, spp, seed, c, stop)
        }
    }
}

/// Camera sample `index` of pixel (`px`, `py`): its sampler (after the pixel-filter and lens
/// dimensions), raster position, pixel-filter weight and primary ray.
#[inline]
fn camera_sample(
    scene: &Scene,
    kind: covray_scene::SamplerKind,
    seed: u64,
    px: u32,
    py: u32,
    index: u32,
) -> (Sampler, Vec2, f32, crate::geometry::Ray) {
    let mut sampler = Sampler::new(kind, seed, px, py, index);
    let (offset, weight) = scene.filter.sample(sampler.get_2d());
    let u_lens = sampler.get_2d();
    let p = Vec2::new(px as f32 + 0.5, py as f32 + 0.5) + offset;
    let ray = scene.camera.generate_ray(p, u_lens);
    (sampler, p, weight, ray)
}

/// The optional (biased) firefly clamp on a sample's luminance; `clamp` 0 (the default) is off.
#[inline]
fn clamp_luminance(l: &mut Rgb, clamp: f32) {
    if clamp > 0.0 {
        let lum = covray_math::spectrum::luminance(*l);
        if lum > clamp {
            *l *= clamp / lum;
        }
    }
}

/// [`render_tile`] for one footprint tracker (monomorphized: trackers not used cost nothing).
#[allow(clippy::too_many_arguments)]
fn render_tile_with<F: Footprints>(
    scene: &Scene,
    t: &Tile,
    first: u32,
    count: u32,
    spp: u32,
    seed: u64,
    c: &mut Counters,
    stop: &dyn Fn() -> bool,
) -> TileSums {
    let n = ((t.x1 - t.x0) * (t.y1 - t.y0)) as usize;
    let mut sums = vec![PixelSums::default(); n];
    let mut fsums = if F::ACTIVE { vec![FootprintSums::default(); n] } else { Vec::new() };
    let kind = scene.sampler.kind;
    let clamp = scene.integrator.clamp;
    let mut k = 0;
    for py in t.y0..t.y1 {
        for px in t.x0..t.x1 {
            if stop() {
                return None;
            }
            let acc = &mut sums[k];
            let mut facc = fsums.get_mut(k);
            k += 1;
            for index in first..first + count {
                let (mut sampler, p, weight, ray) = camera_sample(scene, kind, seed, px, py, index);
                let mut fpt = F::start(&scene.camera, p, ray.d, spp);
                let mut v: SampleValue = path::li(scene, ray, &mut fpt, &mut sampler, c);
                if !(v.l.is_finite() && v.l.min_element() >= 0.0) {
                    c.rejected += 1;
                    v.l = covray_math::Rgb::ZERO;
                } else {
                    clamp_luminance(&mut v.l, clamp);
                }
                acc.add(&v, weight);
                if let Some(f) = facc.as_deref_mut() {
                    f.add(&v.fp, weight);
                }
            }
        }
    }
    Some((sums, F::ACTIVE.then_some(fsums)))
}

/// Light-tracing splats of one tile: (raster position, radiance).
type Splats = Vec<(Vec2, Rgb)>;

/// Samples per pass of a bidirectional render: splats cross tiles, so each pass's splats
/// are merged in tile order before the next (deterministic, and memory bounded by a pass).
const BIDIR_PASS: u32 = 8;

/// [`render_tile`] for `bdpt` (`T` = [`NoCov`]) and `cbdpt` (`T` = [`SubpathTracer`]):
/// camera strategies into the tile's sums (and footprint sums), light tracing into splats for
/// the film.
#[allow(clippy::too_many_arguments)]
fn render_tile_bdpt<T: StartCov>(
    scene: &Scene,
    cam: &CameraModel,
    t: &Tile,
    first: u32,
    count: u32,
    spp: u32,
    seed: u64,
    c: &mut Counters,
    splats: &mut Splats,
) -> (Vec<PixelSums>, Option<Vec<FootprintSums>>) {
    let n = ((t.x1 - t.x0) * (t.y1 - t.y0)) as usize;
    let mut sums = vec![PixelSums::default(); n];
    let mut fsums = if T::ACTIVE { vec![FootprintSums::default(); n] } else { Vec::new() };
    let kind = scene.sampler.kind;
    let clamp = scene.integrator.clamp;
    let mut scratch = bdpt::Scratch::default();
    let mut own = Vec::new();
    let mut k = 0;
    for py in t.y0..t.y1 {
        for px in t.x0..t.x1 {
            let acc = &mut sums[k];
            let mut facc = fsums.get_mut(k);
            k += 1;
            for index in first..first + count {
                let (mut sampler, p, weight, ray) = camera_sample(scene, kind, seed, px, py, index);
                own.clear();
                let mut v: SampleValue =
                    bdpt::li_with::<T>(scene, cam, ray, p, spp, &mut sampler, c, &mut scratch, &mut own);
                let bad = |l: Rgb| !(l.is_finite() && l.min_element() >= 0.0);
                if bad(v.l) || own.iter().any(|(_, l)| bad(*l)) {
                    // The whole sample is rejected, light-tracing part included.
                    c.rejected += 1;
                    v.l = Rgb::ZERO;
                    own.clear();
                } else {
                    clamp_luminance(&mut v.l, clamp);
                }
                acc.add(&v, weight);
                if let Some(f) = facc.as_deref_mut() {
                    f.add(&v.fp, weight);
                }
                splats.extend_from_slice(&own);
            }
        }
    }
    (sums, T::ACTIVE.then_some(fsums))
}

/// Renders the scene into a new film.
pub fn render(
    scene: &Scene,
    opts: &RenderOptions,
    progress: &dyn Progress,
) -> Result<(Film, RenderStats), RenderError> {
    let mut film = Film::new(scene.film.width, scene.film.height);
    let stats = render_into(scene, &mut film, 0, opts.spp.unwrap_or(scene.sampler.spp), opts, progress)?;
    Ok((film, stats))
}

/// Adds samples `[first, first + count)` of every pixel to `film` (so a caller can render
/// progressively, or split a frame across machines and [`Film::merge`] the parts).
pub fn render_into(
    scene: &Scene,
    film: &mut Film,
    first: u32,
    count: u32,
    opts: &RenderOptions,
    progress: &dyn Progress,
) -> Result<RenderStats, RenderError> {
    if matches!(scene.plan.kind, IntegratorKind::Bdpt | IntegratorKind::Cbdpt) {
        return match scene.plan.source {
            FootprintSource::Covariance => {
                render_into_bidir::<SubpathTracer>(scene, film, first, count, opts, progress)
            }
            _ => render_into_bidir::<NoCov>(scene, film, first, count, opts, progress),
        };
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RenderError(format!("cannot start {} render threads: {e}", opts.threads)))?;
    let seed = opts.seed.unwrap_or(scene.sampler.seed);
    let tiles = tiles(scene);
    let done = AtomicUsize::new(0);
    let cancelled = AtomicBool::new(false);
    let t0 = Instant::now();
    // The strata per pixel that footprints are scaled for: the whole render's sample count.
    let spp = opts.spp.unwrap_or(scene.sampler.spp).max(1);
    type TileResult = (Vec<PixelSums>, Option<Vec<FootprintSums>>, Counters, u64);
    let results: Vec<Option<TileResult>> = pool.install(|| {
        tiles
            .par_iter()
            .map(|t| {
                if cancelled.load(Ordering::Relaxed) || progress.cancelled() {
                    cancelled.store(true, Ordering::Relaxed);
                    return None;
                }
                let mut c = Counters::default();
                let stop = || cancelled.load(Ordering::Relaxed) || progress.cancelled();
                let tile = render_tile(scene, t, first, count, spp, seed, &mut c, &stop);
                c.take_thread_events();
                let Some((sums, fsums)) = tile else {
                    cancelled.store(true, Ordering::Relaxed);
                    return None;
                };
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress.update(n as f64 / tiles.len() as f64);
                let samples = sums.len() as u64 * count as u64;
                Some((sums, fsums, c, samples))
            })
            .collect()
    });
    let mut stats = RenderStats {
        seconds: t0.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
        cancelled: cancelled.load(Ordering::Relaxed),
        ..RenderStats::default()
    };
    for (t, r) in tiles.iter().zip(results) {
        let Some((sums, fsums, c, n)) = r else { continue };
        stats.counters.merge(&c);
        stats.samples += n;
        merge_tile(film, t, &sums, fsums.as_deref());
    }
    Ok(stats)
}

/// Adds one tile's pixel sums (and footprint sums, which switch the film's footprint passes
/// on) into `film`, in the tile's row-major order.
fn merge_tile(film: &mut Film, t: &Tile, sums: &[PixelSums], fsums: Option<&[FootprintSums]>) {
    if fsums.is_some() {
        film.enable_footprints();
    }
    let mut k = 0;
    for y in t.y0..t.y1 {
        for x in t.x0..t.x1 {
            let i = (y * film.width + x) as usize;
            film.pixels[i].merge_from(&sums[k]);
            if let (Some(f), Some(fs)) = (film.footprints.as_mut(), fsums) {
                f[i].merge_from(&fs[k]);
            }
            k += 1;
        }
    }
}

/// [`render_into`] for the bidirectional integrators: passes of [`BIDIR_PASS`] samples, each
/// merged (pixel sums and splats, in tile order) before the next.
fn render_into_bidir<T: StartCov>(
    scene: &Scene,
    film: &mut Film,
    first: u32,
    count: u32,
    opts: &RenderOptions,
    progress: &dyn Progress,
) -> Result<RenderStats, RenderError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RenderError(format!("cannot start {} render threads: {e}", opts.threads)))?;
    let seed = opts.seed.unwrap_or(scene.sampler.seed);
    let tiles = tiles(scene);
    let cam = CameraModel::new(&scene.camera, &scene.film, scene.filter.radius());
    let window = scene.film.crop.unwrap_or([0, 0, scene.film.width, scene.film.height]);
    let passes = count.div_ceil(BIDIR_PASS).max(1);
    let total = tiles.len() * passes as usize;
    let done = AtomicUsize::new(0);
    let cancelled = AtomicBool::new(false);
    let t0 = Instant::now();
    let mut stats = RenderStats { threads: pool.current_num_threads(), ..RenderStats::default() };
    film.enable_splats();
    let spp = opts.spp.unwrap_or(scene.sampler.spp).max(1);
    type TileResult = (Vec<PixelSums>, Option<Vec<FootprintSums>>, Splats, Counters, u64);
    let mut start = first;
    while start < first + count {
        let n_pass = BIDIR_PASS.min(first + count - start);
        let results: Vec<Option<TileResult>> = pool.install(|| {
            tiles
                .par_iter()
                .map(|t| {
                    if cancelled.load(Ordering::Relaxed) || progress.cancelled() {
                        cancelled.store(true, Ordering::Relaxed);
                        return None;
                    }
                    let mut c = Counters::default();
                    let mut splats = Vec::new();
                    let (sums, fsums) =
                        render_tile_bdpt::<T>(scene, &cam, t, start, n_pass, spp, seed, &mut c, &mut splats);
                    c.take_thread_events();
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress.update(n as f64 / total as f64);
                    let samples = sums.len() as u64 * n_pass as u64;
                    Some((sums, fsums, splats, c, samples))
                })
                .collect()
        });
        for (t, r) in tiles.iter().zip(results) {
            let Some((sums, fsums, splats, c, n)) = r else { continue };
            stats.counters.merge(&c);
            stats.samples += n;
            merge_tile(film, t, &sums, fsums.as_deref());
            for (p, l) in splats {
                film.splat(p, l, &scene.filter, window);
            }
            if let Some(sp) = film.splats.as_mut() {
                sp.light_paths += n;
            }
        }
        if cancelled.load(Ordering::Relaxed) {
            break;
        }
        start += n_pass;
    }
    stats.seconds = t0.elapsed().as_secs_f64();
    stats.cancelled = cancelled.load(Ordering::Relaxed);
    Ok(stats)
}
