//! A film's sums and a render's statistics as bytes, so that sample chunks rendered in other
//! processes (or on other machines) can travel and merge exactly ([`Film::merge`]).
//!
//! The format is this build's own (little-endian, f64 sums as they are, with a magic word and a
//! version): it carries partial renders between covray processes of one version, it is not an
//! archive format. Decoding checks every length and count and fails with a message, never a
//! panic, on truncated or foreign bytes.

use crate::film::{Film, FootprintSums, PixelSums, SplatSums};
use crate::integrator::Counters;
use crate::render::RenderStats;

const MAGIC: &[u8; 8] = b"covrayF1";
const HAS_FOOTPRINTS: u8 = 1;
const HAS_SPLATS: u8 = 2;

/// f64 values per pixel of [`PixelSums`] (its `n` travels as a u32 after them).
const PIXEL_F64: usize = 15;
/// f64 values per pixel of [`FootprintSums`].
const FOOTPRINT_F64: usize = 17;

/// Why bytes could not be read back as a film.
#[derive(Debug, PartialEq)]
pub struct DecodeError(pub String);

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

struct Writer(Vec<u8>);

impl Writer {
    fn f64s(&mut self, v: &[f64]) {
        v.iter().for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| {
            DecodeError(format!("film bytes end at {} of {} needed", self.bytes.len(), self.at + n))
        })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = self.f64()?;
        }
        Ok(out)
    }
}

fn stats_words(s: &RenderStats) -> [u64; 16] {
    let c = &s.counters;
    let l = &c.lookups;
    [
        s.seconds.to_bits(),
        s.samples,
        s.threads as u64,
        s.cancelled as u64,
        c.camera_rays,
        c.extension_rays,
        c.shadow_rays,
        c.rejected,
        c.refiltered,
        c.psd_repairs,
        c.clamped,
        l.nearest,
        l.bilinear,
        l.trilinear,
        l.ewa,
        l.ewa_taps,
    ]
}

/// Sample ranges a part may list (a merge of more chunks than this is refused).
pub const MAX_RANGES: usize = 1 << 16;

/// A partial render: the sums of some sample ranges of one frame, with what a merge must
/// check (the frame's samples per pixel and seed, which ranges are in).
#[derive(Clone, Debug)]
pub struct Part {
    /// The sums.
    pub film: Film,
    /// Sampling statistics of the ranges.
    pub stats: RenderStats,
    /// The frame's samples per pixel (footprints are scaled for it).
    pub spp: u32,
    /// The sampler seed.
    pub seed: u64,
    /// Sample index ranges `[first, first + count)` summed, sorted and disjoint.
    pub ranges: Vec<(u32, u32)>,
}

impl Part {
    /// Adds `other` (another part of the same frame) to this one. Refused, with the reason,
    /// when the two are not parts of one frame or share sample indices (which would count
    /// those samples twice).
    pub fn merge(&mut self, other: &Part) -> Result<(), String> {
        let (a, b) = (&self.film, &other.film);
        if (a.width, a.height) != (b.width, b.height) {
            return Err(format!("film sizes differ: {}x{} and {}x{}", a.width, a.height, b.width, b.height));
        }
        if (self.spp, self.seed) != (other.spp, other.seed) {
            return Err(format!(
                "parts of different renders: spp {} seed {} and spp {} seed {}",
                self.spp, self.seed, other.spp, other.seed
            ));
        }
        if a.footprints.is_some() != b.footprints.is_some() || a.splats.is_some() != b.splats.is_some() {
            return Err(
                "parts of different integrators (one has footprint or splat sums, the other not)".into()
            );
        }
        let mut ranges: Vec<(u32, u32)> = self.ranges.iter().chain(&other.ranges).copied().collect();
        ranges.sort_unstable();
        for p in ranges.windows(2) {
            if p[0].0 as u64 + p[0].1 as u64 > p[1].0 as u64 {
                return Err(format!(
                    "sample ranges overlap: [{}, {}) and [{}, {})",
                    p[0].0,
                    p[0].0 + p[0].1,
                    p[1].0,
                    p[1].0 + p[1].1
                ));
            }
        }
        if ranges.len() > MAX_RANGES {
            return Err(format!("more than {MAX_RANGES} sample ranges"));
        }
        self.film.merge(&other.film);
        merge_stats(&mut self.stats, &other.stats);
        self.ranges = ranges;
        Ok(())
    }
}

/// Encodes a part.
pub fn encode(part: &Part) -> Vec<u8> {
    let (film, stats) = (&part.film, &part.stats);
    let n = film.pixels.len();
    let mut w = Writer(Vec::with_capacity(64 + n * 8 * (PIXEL_F64 + FOOTPRINT_F64 + 4)));
    w.0.extend_from_slice(MAGIC);
    w.0.extend_from_slice(&part.spp.to_le_bytes());
    w.u64(part.seed);
    w.0.extend_from_slice(&(part.ranges.len() as u32).to_le_bytes());
    for &(a, c) in &part.ranges {
        w.0.extend_from_slice(&a.to_le_bytes());
        w.0.extend_from_slice(&c.to_le_bytes());
    }
    w.0.extend_from_slice(&film.width.to_le_bytes());
    w.0.extend_from_slice(&film.height.to_le_bytes());
    let flags = if film.footprints.is_some() { HAS_FOOTPRINTS } else { 0 }
        | if film.splats.is_some() { HAS_SPLATS } else { 0 };
    w.0.push(flags);
    stats_words(stats).iter().for_each(|&x| w.u64(x));
    for p in &film.pixels {
        w.f64s(&[p.w]);
        w.f64s(&p.l);
        w.f64s(&p.l2);
        w.f64s(&p.albedo);
        w.f64s(&p.normal);
        w.f64s(&[p.depth, p.alpha]);
        w.0.extend_from_slice(&p.n.to_le_bytes());
    }
    if let Some(f) = &film.footprints {
        for p in f {
            w.f64s(&p.first);
            w.f64s(&p.indirect);
            w.f64s(&p.texels_first);
            w.f64s(&p.texels_indirect);
            w.f64s(&p.filtered);
        }
    }
    if let Some(sp) = &film.splats {
        w.u64(sp.light_paths);
        sp.l.iter().for_each(|l| w.f64s(l));
    }
    w.0
}

/// Decodes what [`encode`] wrote.
pub fn decode(bytes: &[u8]) -> Result<Part, DecodeError> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(MAGIC.len()).ok() != Some(MAGIC.as_slice()) {
        return Err(DecodeError("not a covray film (wrong magic word or another covray version)".into()));
    }
    let spp = r.u32()?;
    let seed = r.u64()?;
    let n_ranges = r.u32()? as usize;
    if n_ranges > MAX_RANGES {
        return Err(DecodeError(format!("{n_ranges} sample ranges (at most {MAX_RANGES})")));
    }
    let mut ranges: Vec<(u32, u32)> = Vec::with_capacity(n_ranges);
    for _ in 0..n_ranges {
        let (first, count) = (r.u32()?, r.u32()?);
        let end = first as u64 + count as u64;
        let overlaps = ranges.last().is_some_and(|&(a, c)| a as u64 + c as u64 > first as u64);
        if count == 0 || end > spp as u64 || overlaps {
            return Err(DecodeError(format!(
                "sample range [{first}, {end}) is empty, beyond the frame's {spp} samples, or out of order"
            )));
        }
        ranges.push((first, count));
    }
    let (width, height) = (r.u32()?, r.u32()?);
    let n = (width as u64) * (height as u64);
    let flags = r.take(1)?[0];
    if flags & !(HAS_FOOTPRINTS | HAS_SPLATS) != 0 {
        return Err(DecodeError(format!("unknown film flags {flags:#x}")));
    }
    // Size check before allocating: a damaged header must not ask for terabytes.
    let per_pixel = 8 * PIXEL_F64 as u64
        + 4
        + if flags & HAS_FOOTPRINTS != 0 { 8 * FOOTPRINT_F64 as u64 } else { 0 }
        + if flags & HAS_SPLATS != 0 { 24 } else { 0 };
    let header = r.at as u64 + 16 * 8 + if flags & HAS_SPLATS != 0 { 8 } else { 0 };
    let want = n.checked_mul(per_pixel).and_then(|b| b.checked_add(header));
    if want != Some(bytes.len() as u64) {
        return Err(DecodeError(format!(
            "a {width}x{height} film with flags {flags:#x} takes {} bytes, these are {}",
            want.map_or("too many".to_string(), |b| b.to_string()),
            bytes.len()
        )));
    }
    let mut words = [0u64; 16];
    for x in &mut words {
        *x = r.u64()?;
    }
    let stats = RenderStats {
        seconds: f64::from_bits(words[0]),
        samples: words[1],
        threads: words[2] as usize,
        cancelled: words[3] != 0,
        counters: Counters {
            camera_rays: words[4],
            extension_rays: words[5],
            shadow_rays: words[6],
            rejected: words[7],
            refiltered: words[8],
            psd_repairs: words[9],
            clamped: words[10],
            lookups: crate::texture::stats::LookupCounts {
                nearest: words[11],
                bilinear: words[12],
                trilinear: words[13],
                ewa: words[14],
                ewa_taps: words[15],
            },
        },
    };
    let n = n as usize;
    let mut film = Film::new(width, height);
    for p in &mut film.pixels {
        let [w, l0, l1, l2, q0, q1, q2, a0, a1, a2, n0, n1, n2, depth, alpha] = r.f64s::<PIXEL_F64>()?;
        *p = PixelSums {
            w,
            n: r.u32()?,
            l: [l0, l1, l2],
            l2: [q0, q1, q2],
            albedo: [a0, a1, a2],
            normal: [n0, n1, n2],
            depth,
            alpha,
        };
    }
    if flags & HAS_FOOTPRINTS != 0 {
        let mut f = vec![FootprintSums::default(); n];
        for p in &mut f {
            p.first = r.f64s()?;
            p.indirect = r.f64s()?;
            p.texels_first = r.f64s()?;
            p.texels_indirect = r.f64s()?;
            p.filtered = r.f64s()?;
        }
        film.footprints = Some(f);
    }
    if flags & HAS_SPLATS != 0 {
        let light_paths = r.u64()?;
        let mut l = vec![[0.0; 3]; n];
        for px in &mut l {
            *px = r.f64s()?;
        }
        film.splats = Some(SplatSums { l, light_paths });
    }
    Ok(Part { film, stats, spp, seed, ranges })
}

/// Adds `b`'s statistics to `a`'s: counts and seconds add (the seconds become the sampling
/// time spent over all parts), the thread count is the largest, and a merge is cancelled if any
/// part was.
pub fn merge_stats(a: &mut RenderStats, b: &RenderStats) {
    a.seconds += b.seconds;
    a.samples += b.samples;
    a.threads = a.threads.max(b.threads);
    a.cancelled |= b.cancelled;
    a.counters.merge(&b.counters);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::{FootprintSample, SampleValue};
    use covray_math::{Rgb, Vec3A};

    fn film(footprints: bool, splats: bool) -> Film {
        let mut f = Film::new(3, 2);
        for (i, p) in f.pixels.iter_mut().enumerate() {
            let v = SampleValue {
                l: Rgb::new(i as f32, 0.5, 2.0),
                albedo: Rgb::splat(0.25),
                normal: Vec3A::Z,
                depth: 1.5 + i as f32,
                alpha: 1.0,
                fp: FootprintSample::default(),
            };
            p.add(&v, 0.75);
            p.add(&v, 0.125);
        }
        if footprints {
            f.enable_footprints();
            let s = FootprintSample { first: Some([1.0, 0.5, 0.2, 0.1]), filtered: 2, ..Default::default() };
            f.footprints.as_mut().unwrap()[4].add(&s, 0.5);
        }
        if splats {
            f.enable_splats();
            let sp = f.splats.as_mut().unwrap();
            sp.l[5] = [0.1, 0.2, 0.3];
            sp.light_paths = 12;
        }
        f
    }

    fn stats() -> RenderStats {
        let mut s = RenderStats { seconds: 1.25, samples: 12, threads: 2, ..RenderStats::default() };
        s.counters.rejected = 3;
        s.counters.lookups.ewa_taps = 99;
        s
    }

    fn part(fp: bool, sp: bool, range: (u32, u32)) -> Part {
        Part { film: film(fp, sp), stats: stats(), spp: 16, seed: 7, ranges: vec![range] }
    }

    #[test]
    fn round_trips_every_sum_exactly() {
        for (fp, sp) in [(false, false), (true, false), (false, true), (true, true)] {
            let p = part(fp, sp, (4, 8));
            let q = decode(&encode(&p)).expect("decodes");
            assert_eq!(format!("{q:?}"), format!("{p:?}"));
        }
    }

    #[test]
    fn damaged_bytes_are_errors_not_panics() {
        let bytes = encode(&part(true, true, (0, 4)));
        for cut in [0, 7, 8, 16, 17, 100, bytes.len() - 1] {
            assert!(decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode(&longer).is_err());
        let mut huge = bytes.clone();
        // After the magic word (8), spp (4), seed (8), one range (4 + 8): width, height, flags.
        huge[32..36].copy_from_slice(&u32::MAX.to_le_bytes());
        huge[36..40].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&huge).unwrap_err().0.contains("takes"));
        let mut ranges = bytes.clone();
        ranges[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&ranges).unwrap_err().0.contains("sample ranges"));
        let mut flags = bytes;
        flags[40] = 0x80;
        assert!(decode(&flags).unwrap_err().0.contains("flags"));
    }

    #[test]
    fn ranges_beyond_the_frame_or_overlapping_do_not_decode() {
        for ranges in [vec![(12, 8)], vec![(0, 0)], vec![(0, 4), (2, 4)], vec![(u32::MAX, u32::MAX)]] {
            let p = Part { ranges: ranges.clone(), ..part(false, false, (0, 1)) };
            let e = decode(&encode(&p)).unwrap_err();
            assert!(e.0.contains("sample range"), "{ranges:?}: {e}");
        }
    }

    #[test]
    fn merge_refuses_overlaps_and_foreign_parts() {
        let mut a = part(true, false, (0, 4));
        a.merge(&part(true, false, (8, 8))).expect("disjoint");
        a.merge(&part(true, false, (4, 4))).expect("fills the gap");
        assert_eq!(a.ranges, vec![(0, 4), (4, 4), (8, 8)]);
        assert_eq!(a.film.pixels[0].n, 6);
        assert!(a.merge(&part(true, false, (6, 1))).unwrap_err().contains("overlap"));
        assert!(a.merge(&part(false, false, (16, 1))).unwrap_err().contains("integrators"));
        let mut other_seed = part(true, false, (16, 1));
        other_seed.seed = 8;
        assert!(a.merge(&other_seed).unwrap_err().contains("different renders"));
        let mut small = part(true, false, (16, 1));
        small.film = Film::new(1, 1);
        small.film.enable_footprints();
        assert!(a.merge(&small).unwrap_err().contains("sizes"));
        assert_eq!(a.film.pixels[0].n, 6, "a refused merge changes nothing");
    }

    #[test]
    fn stats_merge_adds_counts() {
        let mut a = stats();
        merge_stats(&mut a, &RenderStats { threads: 4, cancelled: true, ..stats() });
        assert_eq!((a.samples, a.threads, a.cancelled, a.counters.rejected), (24, 4, true, 6));
        assert_eq!(a.seconds, 2.5);
    }
}
