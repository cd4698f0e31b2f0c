//! The quadrature behind the stored widening-compensation tables (`microfacet.rs` module
//! docs, `albedo_tables.rs`): built only for the test that checks the stored tables against it
//! and the one that rewrites them.

use crate::beckmann::Beckmann;
use crate::fresnel::fr_dielectric;
use crate::microfacet::{
    COMPENSATION_ALPHA_MAX, Shape, Smith, TAB_N, TrowbridgeReitz, e_table, e1_table, grid_value,
};
use crate::multiscatter::{SPEC_N, spec_grid};
use crate::specular_tables::SPEC_R;
use covray_math::frame::reflect;
use covray_math::{Vec2, Vec3A};

/// Quadrature points per axis of one table entry.
const TAB_Q: usize = 64;

/// E(wo) with F = 1 of one distribution of widths (`ax`, `ay`): quadrature over its visible
/// normals (GGX; weight G2 / G1(wo)) or, for the normal-map aggregate, over its Beckmann NDF
/// (weight 1 for facets that face wo and reflect above the horizon),
/// the radial sample number warped as u = 1 − (1 − t)² so that the tail (normals that reflect
/// below the horizon, at u → 1) is resolved.
fn albedo_quadrature(shape: Shape, ax: f32, ay: f32, wo: Vec3A) -> f32 {
    let ggx = TrowbridgeReitz::new(ax, ay);
    let beckmann = Beckmann::new(ax, ay);
    let g1 = ggx.g1(wo) as f64;
    let mut sum = 0.0f64;
    for i in 0..TAB_Q {
        let t = (i as f32 + 0.5) / TAB_Q as f32;
        let ux = 1.0 - (1.0 - t) * (1.0 - t);
        let w = 2.0 * (1.0 - t) as f64;
        for j in 0..TAB_Q {
            let u = Vec2::new(ux, (j as f32 + 0.5) / TAB_Q as f32);
            let wm = match shape {
                Shape::Ggx => ggx.sample_visible(wo, u),
                Shape::MapAggregate => beckmann.sample(u),
            };
            let wi = reflect(wo, wm);
            if !(wi.z > 0.0) {
                continue;
            }
            sum += w * match shape {
                Shape::Ggx => ggx.g(wo, wi) as f64 / g1,
                // f cos θi / pdf of the aggregate under its NDF sampler: 1 for facets facing wo.
                Shape::MapAggregate => f64::from(u8::from(wo.dot(wm) > 0.0)),
            };
        }
    }
    (sum / (TAB_Q * TAB_Q) as f64) as f32
}

/// A [`TAB_N`]² table whose row i is `row(i)`, the rows computed on all cores (one table is
/// ~2.2 million quadrature samples).
fn build_table(row: impl Fn(usize) -> [f32; TAB_N] + Sync) -> Vec<f32> {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(TAB_N);
    let mut rows = vec![[0.0f32; TAB_N]; TAB_N];
    std::thread::scope(|scope| {
        for (w, chunk) in rows.chunks_mut(TAB_N.div_ceil(workers)).enumerate() {
            let row = &row;
            scope.spawn(move || {
                for (k, r) in chunk.iter_mut().enumerate() {
                    *r = row(w * TAB_N.div_ceil(workers) + k);
                }
            });
        }
    });
    rows.concat()
}

/// E₁ of `shape` over the (αx, αy) grid (row-major; symmetric), by quadrature.
fn compute_e1_table(shape: Shape) -> Vec<f32> {
    let mut t = build_table(|i| {
        // The upper triangle (j ≥ i) only; the lower is mirrored below.
        let mut r = [0.0f32; TAB_N];
        for (j, e) in r.iter_mut().enumerate().skip(i) {
            let (ax, ay) = (grid_value(i, COMPENSATION_ALPHA_MAX), grid_value(j, COMPENSATION_ALPHA_MAX));
            *e = albedo_quadrature(shape, ax, ay, Vec3A::Z);
        }
        r
    });
    for i in 0..TAB_N {
        for j in 0..i {
            t[i * TAB_N + j] = t[j * TAB_N + i];
        }
    }
    t
}

/// E(μ; α) of isotropic `shape` over the (α, μ) grid (row-major, α along rows), by quadrature.
fn compute_e_table(shape: Shape) -> Vec<f32> {
    build_table(|i| {
        let a = grid_value(i, COMPENSATION_ALPHA_MAX);
        let mut r = [0.0f32; TAB_N];
        for (j, e) in r.iter_mut().enumerate() {
            let mu = grid_value(j, 1.0).max(1e-3);
            let wo = Vec3A::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            *e = albedo_quadrature(shape, a, a, wo);
        }
        r
    })
}

/// R(α, μ, z) / F(μ) of the specular table (`crate::multiscatter` module docs), R the mean of
/// the exact dielectric Fresnel over the light a GGX lobe reflects from wo, E_F / E, by
/// quadrature over
/// its visible normals (48² points, the radial number warped as in [`albedo_quadrature`]).
fn specular_ratio(alpha: f32, mu: f32, eta: f32) -> f32 {
    const Q: usize = 48;
    let ggx = TrowbridgeReitz::new(alpha, alpha);
    let wo = Vec3A::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let g1 = ggx.g1(wo) as f64;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..Q {
        let t = (i as f32 + 0.5) / Q as f32;
        let ux = 1.0 - (1.0 - t) * (1.0 - t);
        let w = 2.0 * (1.0 - t) as f64;
        for j in 0..Q {
            let wm = ggx.sample_visible(wo, Vec2::new(ux, (j as f32 + 0.5) / Q as f32));
            let wi = reflect(wo, wm);
            if !(wi.z > 0.0) {
                continue;
            }
            let e = w * ggx.g(wo, wi) as f64 / g1;
            num += e * fr_dielectric(wo.dot(wm).abs(), eta) as f64;
            den += e;
        }
    }
    let f = fr_dielectric(mu, eta) as f64;
    if den > 0.0 && f > 0.0 { (num / den / f) as f32 } else { 1.0 }
}

/// The specular table over (α, μ, z) (row-major, z fastest), by quadrature, on all cores.
fn compute_spec_table() -> Vec<f32> {
    let n = SPEC_N;
    let workers = std::thread::available_parallelism().map_or(1, |k| k.get()).min(n);
    let mut planes = vec![vec![0.0f32; n * n]; n];
    std::thread::scope(|scope| {
        for (w, chunk) in planes.chunks_mut(n.div_ceil(workers)).enumerate() {
            scope.spawn(move || {
                for (k, plane) in chunk.iter_mut().enumerate() {
                    let alpha = spec_grid(w * n.div_ceil(workers) + k);
                    for j in 0..n {
                        let mu = spec_grid(j).max(1e-3);
                        for z in 0..n {
                            let f0 = (z as f64 / (n - 1) as f64).powi(4);
                            let s = f0.sqrt().min(1.0 - 1e-6);
                            let eta = ((1.0 + s) / (1.0 - s)) as f32;
                            plane[j * n + z] = specular_ratio(alpha, mu, eta);
                        }
                    }
                }
            });
        }
    });
    planes.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stored_and_computed() -> [(&'static str, &'static [f32], Vec<f32>); 4] {
        [
            ("E1_GGX", e1_table(Shape::Ggx), compute_e1_table(Shape::Ggx)),
            ("E1_MAP", e1_table(Shape::MapAggregate), compute_e1_table(Shape::MapAggregate)),
            ("E_GGX", e_table(Shape::Ggx), compute_e_table(Shape::Ggx)),
            ("E_MAP", e_table(Shape::MapAggregate), compute_e_table(Shape::MapAggregate)),
        ]
    }

    /// The stored tables are what the quadrature gives (to f32 round-off of libm's functions,
    /// which may differ between platforms in the last bit).
    #[test]
    fn stored_albedo_tables_are_the_quadrature() {
        for (name, stored, computed) in stored_and_computed() {
            assert_eq!(stored.len(), TAB_N * TAB_N);
            for (k, (a, b)) in stored.iter().zip(&computed).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-6,
                    "{name}[{k}]: stored {a}, quadrature {b}: regenerate the tables"
                );
            }
        }
    }

    /// The stored specular table is the quadrature's (as above).
    #[test]
    fn stored_specular_table_is_the_quadrature() {
        let computed = compute_spec_table();
        assert_eq!(SPEC_R.len(), computed.len());
        for (k, (a, b)) in SPEC_R.iter().zip(&computed).enumerate() {
            assert!((a - b).abs() <= 1e-6, "SPEC_R[{k}]: stored {a}, quadrature {b}: regenerate the tables");
        }
    }

    /// Rewrites `specular_tables.rs` from the quadrature.
    #[test]
    #[ignore]
    fn regenerate_specular_table() {
        let mut out = String::from(
            "//! The specular-layer albedo ratio R(α, μ, z) (`multiscatter.rs` module docs), written\n\
             //! by `cargo test -p covray-bsdf --release -- --ignored regenerate_specular_table`; do\n\
             //! not edit. Row-major SPEC_N³ over (α, μ, z = F0^¼), z fastest.\n\n\
             use crate::multiscatter::SPEC_N;\n\n\
             /// `SPEC_R`.\n\
             pub(crate) static SPEC_R: [f32; SPEC_N * SPEC_N * SPEC_N] = [\n",
        );
        for row in compute_spec_table().chunks(SPEC_N) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
            out += &format!("    {},\n", cells.join(", "));
        }
        out += "];\n";
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/specular_tables.rs");
        std::fs::write(path, out).expect("write specular_tables.rs");
    }

    /// Rewrites `albedo_tables.rs` from the quadrature (after a change to the tables' grid,
    /// quadrature or shapes).
    #[test]
    #[ignore]
    fn regenerate_albedo_tables() {
        let mut out = String::from(
            "//! The widening-compensation albedo tables (`microfacet.rs` module docs), written by\n\
             //! `cargo test -p covray-bsdf --release -- --ignored regenerate_albedo_tables`; do not\n\
             //! edit. Row-major TAB_N × TAB_N: E₁ over (αx, αy), E over (α, μ).\n\n\
             use crate::microfacet::TAB_N;\n",
        );
        for (name, _, t) in stored_and_computed() {
            out += &format!("\n/// `{name}`.\npub(crate) static {name}: [f32; TAB_N * TAB_N] = [\n");
            for row in t.chunks(TAB_N) {
                let cells: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
                out += &format!("    {},\n", cells.join(", "));
            }
            out += "];\n";
        }
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/albedo_tables.rs");
        std::fs::write(path, out).expect("write albedo_tables.rs");
    }
}
