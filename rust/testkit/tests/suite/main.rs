//! covray's integration suites, one module a subject, linked into one test binary: each
//! binary links the whole renderer with thin LTO, so one binary instead of one per file keeps
//! `cargo test --release` short (touching covray-core, then rebuilding the suites: 498 s as 26
//! binaries, 65 s as one) and its target folder small.
//! Run one subject with a filter: `cargo test --release -p covray-testkit --test suite bdpt::`.

mod accel_negative_zero;
mod accel_timings;
mod bdpt;
mod bdpt_shading_normals;
mod bsdf_chi2;
mod bsdf_energy;
mod camera_texture_material;
mod cbdpt;
mod covariance_camera;
mod covariance_props;
mod cpt_brute_force;
mod cpt_light_sampling;
mod displacement;
mod footprint_view;
mod fuzz_scene;
mod integrators_analytic;
mod lights_extended;
mod mesh_attributes;
mod multiscatter;
mod normal_map_filtering;
mod normal_map_highlight;
mod pattern_graph;
mod peer_mitsuba;
mod ray_differentials;
mod render_loop;
mod texture_filters;
mod texture_grazing;
