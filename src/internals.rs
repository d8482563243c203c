//! The stages behind the façade, one module per stage of the data's way
//! through: kernels and building blocks for the benches, property tests
//! and fuzz targets. Not a stable API: it changes without notice.

#[path = "adapt/mod.rs"]
pub mod adapt;
#[path = "buffers.rs"]
pub mod buffers;
#[path = "colour/mod.rs"]
pub mod colour;
#[path = "config.rs"]
pub mod config;
#[path = "curve/mod.rs"]
pub mod curve;
#[path = "effects/mod.rs"]
pub mod effects;
#[path = "error.rs"]
pub mod error;
#[path = "farm.rs"]
pub mod farm;
#[path = "grid.rs"]
pub mod grid;
#[path = "html.rs"]
pub mod html;
#[path = "input/mod.rs"]
pub mod input;
#[path = "json.rs"]
pub mod json;
#[path = "mapper.rs"]
pub mod mapper;
#[path = "metrics/mod.rs"]
pub mod metrics;
#[path = "output/mod.rs"]
pub mod output;
#[path = "pipeline/mod.rs"]
pub mod pipeline;
#[path = "plan/mod.rs"]
pub mod plan;
#[path = "quantise.rs"]
pub mod quantise;
#[path = "render.rs"]
pub mod render;
#[path = "report.rs"]
pub mod report;
#[path = "resume.rs"]
pub mod resume;
#[path = "rows.rs"]
pub mod rows;
#[path = "simd.rs"]
pub(crate) mod simd;
#[path = "stats/mod.rs"]
pub mod stats;
#[cfg(test)]
#[path = "testing.rs"]
pub(crate) mod testing;
#[path = "view.rs"]
pub mod view;
