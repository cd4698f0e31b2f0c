//! A process-wide cache of loaded image textures, for processes that build many scenes from the
//! same files: a render-farm worker rendering frame after frame of one stage decodes each image
//! and builds its pyramid once, not once a frame.
//!
//! Off by default (a budget of zero bytes): a single render holds its textures only as long as
//! its scene. An entry is keyed by the texture's whole description (file paths, colour space,
//! filter, wraps, placement) and checked against each file's size and modification time on
//! every hit, so an edited file is read again. Textures whose load produced a warning (an
//! unreadable file, bad texels) are never cached: the next scene reads and reports them again.
//! Least recently used entries are dropped past the budget.

use super::Texture;
use covray_scene::{ImageSource, TextureDesc};
use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};
use std::time::SystemTime;

/// What the cache holds and has done.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// The budget in bytes (0: off).
    pub max_bytes: usize,
    /// Bytes of texels held.
    pub bytes: usize,
    /// Textures held.
    pub entries: usize,
    /// Lookups answered from the cache.
    pub hits: u64,
    /// Textures loaded from their files (misses, while the cache is on).
    pub loads: u64,
}

struct Entry {
    texture: Texture,
    stamps: Vec<Stamp>,
    bytes: usize,
    last_use: u64,
}

/// A file's identity as far as a cache can tell: its size and modification time.
type Stamp = (u64, Option<SystemTime>);

#[derive(Default)]
struct Cache {
    entries: HashMap<String, Entry>,
    stats: CacheStats,
    clock: u64,
}

static CACHE: Mutex<Option<Cache>> = Mutex::new(None);

fn with<R>(f: impl FnOnce(&mut Cache) -> R) -> R {
    let mut g = CACHE.lock().unwrap_or_else(PoisonError::into_inner);
    f(g.get_or_insert_with(Cache::default))
}

/// Sets the budget (0 turns the cache off and empties it) and returns the stats after.
pub fn set_budget(max_bytes: usize) -> CacheStats {
    with(|c| {
        c.stats.max_bytes = max_bytes;
        c.evict();
        c.stats
    })
}

/// The cache's stats.
pub fn stats() -> CacheStats {
    with(|c| c.stats)
}

/// The files a texture reads, if it reads only files (inline texels and checkers are not
/// cached: they cost nothing to load, or are already in memory).
fn files(t: &TextureDesc) -> Option<Vec<&str>> {
    match t {
        TextureDesc::Image { source: ImageSource::Path(p), .. } => Some(vec![p.as_str()]),
        TextureDesc::Udim { tiles, .. } => tiles
            .iter()
            .map(|t| match &t.source {
                ImageSource::Path(p) => Some(p.as_str()),
                ImageSource::Inline { .. } => None,
            })
            .collect(),
        _ => None,
    }
}

fn stamp(path: &str) -> Option<Stamp> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.len(), m.modified().ok()))
}

/// The cache key of a texture description (the name is not part of it: two scenes may name
/// the same file differently).
fn key(t: &TextureDesc) -> Option<String> {
    let mut t = t.clone();
    match &mut t {
        TextureDesc::Image { name, .. } | TextureDesc::Udim { name, .. } => name.clear(),
        TextureDesc::Checker { .. } => return None,
    }
    // Debug prints every field, floats exactly (shortest round-trip form).
    Some(format!("{t:?}"))
}

/// Bytes of texels a texture holds (pyramids included).
pub fn texture_bytes(t: &Texture) -> usize {
    let image = |i: &super::ImageTexture| match &i.mip {
        Some(m) => (0..m.levels()).map(|k| m.level(k).data.len() * 4).sum(),
        None => i.image.data.len() * 4,
    };
    match t {
        Texture::Image(i) => image(i),
        Texture::Udim(u) => u.tiles.iter().map(image).sum(),
        _ => 0,
    }
}

/// The cached texture for `desc`, or `load()`'s result, cached when it has no warnings and
/// fits the budget. Returns the texture, the load's warnings (none for a hit) and whether it
/// came from the cache.
pub fn get_or_load(
    desc: &TextureDesc,
    load: impl FnOnce() -> (Texture, Vec<String>),
) -> (Texture, Vec<String>, bool) {
    let cacheable = (stats().max_bytes > 0).then(|| files(desc).zip(key(desc))).flatten();
    let Some((paths, key)) = cacheable else {
        let (t, w) = load();
        return (t, w, false);
    };
    let stamps: Option<Vec<Stamp>> = paths.iter().map(|p| stamp(p)).collect();
    let hit = with(|c| {
        c.clock += 1;
        let clock = c.clock;
        match c.entries.get_mut(&key) {
            Some(e) if stamps.as_ref() == Some(&e.stamps) => {
                e.last_use = clock;
                c.stats.hits += 1;
                Some(e.texture.clone())
            }
            Some(_) => {
                // The file changed (or went away): forget the stale copy.
                if let Some(e) = c.entries.remove(&key) {
                    c.stats.bytes -= e.bytes;
                    c.stats.entries -= 1;
                }
                None
            }
            None => None,
        }
    });
    if let Some(t) = hit {
        return (t, Vec::new(), true);
    }
    let (texture, warnings) = load();
    with(|c| {
        c.stats.loads += 1;
        let bytes = texture_bytes(&texture);
        if let (true, Some(stamps)) = (warnings.is_empty() && bytes <= c.stats.max_bytes, stamps) {
            c.clock += 1;
            let e = Entry { texture: texture.clone(), stamps, bytes, last_use: c.clock };
            if let Some(old) = c.entries.insert(key, e) {
                c.stats.bytes -= old.bytes;
                c.stats.entries -= 1;
            }
            c.stats.bytes += bytes;
            c.stats.entries += 1;
            c.evict();
        }
    });
    (texture, warnings, false)
}

impl Cache {
    /// Drops least recently used entries until the held bytes fit the budget.
    fn evict(&mut self) {
        while self.stats.bytes > self.stats.max_bytes {
            let Some(k) = self.entries.iter().min_by_key(|(_, e)| e.last_use).map(|(k, _)| k.clone()) else {
                break;
            };
            if let Some(e) = self.entries.remove(&k) {
                self.stats.bytes -= e.bytes;
                self.stats.entries -= 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Image, ImageTexture};
    use covray_math::Vec2;
    use covray_scene::{ColorSpace, TexFilter, WrapMode};
    use std::sync::Arc;

    fn desc(path: &str) -> TextureDesc {
        serde_json::from_value(serde_json::json!({
            "type": "image", "name": "t", "source": {"path": path}, "color_space": "linear"
        }))
        .expect("a texture desc")
    }

    fn texture() -> Texture {
        let img = Arc::new(Image::from_linear(4, 4, 1, vec![0.5; 16]).0);
        Texture::Image(ImageTexture::new(img, TexFilter::Ewa, WrapMode::Repeat, Vec2::ONE, Vec2::ZERO))
    }

    /// One test for the whole cache: it is process-wide state.
    #[test]
    fn hits_reloads_on_change_and_respects_the_budget() {
        let _ = ColorSpace::Linear;
        let dir = std::env::temp_dir().join(format!("covray-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.png"), dir.join("b.png"));
        std::fs::write(&a, b"a").unwrap();
        std::fs::write(&b, b"b").unwrap();
        let (da, db) = (desc(a.to_str().unwrap()), desc(b.to_str().unwrap()));
        let loads = std::cell::Cell::new(0);
        let load = || {
            loads.set(loads.get() + 1);
            (texture(), Vec::new())
        };

        // Off: every call loads.
        set_budget(0);
        get_or_load(&da, load);
        get_or_load(&da, load);
        assert_eq!(loads.get(), 2);

        let one = texture_bytes(&texture());
        assert!(one > 16 * 4, "the pyramid counts: {one}");
        set_budget(one);
        get_or_load(&da, load);
        get_or_load(&da, load);
        assert_eq!(loads.get(), 3, "the second call is a hit");
        // The name is not part of the key.
        let mut renamed = da.clone();
        if let TextureDesc::Image { name, .. } = &mut renamed {
            *name = "other".into();
        }
        get_or_load(&renamed, load);
        assert_eq!(loads.get(), 3);

        // A second texture evicts the first (the budget holds one).
        get_or_load(&db, load);
        assert_eq!((stats().entries, stats().bytes), (1, one));
        get_or_load(&da, load);
        assert_eq!(loads.get(), 5);

        // An edited file is read again.
        std::thread::sleep(std::time::Duration::from_millis(20));
        std::fs::write(&a, b"a, edited").unwrap();
        get_or_load(&da, load);
        assert_eq!(loads.get(), 6);

        // A load with warnings is not kept.
        set_budget(0);
        set_budget(10 * one);
        get_or_load(&db, || (texture(), vec!["bad texels".into()]));
        get_or_load(&db, load);
        assert_eq!(loads.get(), 7);
        assert_eq!(stats().entries, 1);
        set_budget(0);
        assert_eq!((stats().entries, stats().bytes), (0, 0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
