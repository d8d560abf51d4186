//! The Rerun SDK names the viewer hooks use, taken from `re_sdk` and `re_sdk_types` directly.
//! The `rerun` crate re-exports the same names, but its `sdk` feature also builds the
//! dataset-server client, authentication, analytics and chunk-store crates (51 crates,
//! ~250 s of a clean build's CPU on the 2-core machine) that writing or streaming a
//! recording never touches. The viewer modules `use` this module `as rerun`.

pub use re_sdk::log::TimeColumn;
pub use re_sdk::{ApplicationId, RecordingStream, RecordingStreamBuilder, blueprint, log};
pub use re_sdk_types::archetypes::{
    Arrows3D, BarChart, LineStrips3D, Points3D, Scalars, SeriesPoints, TextLog, Transform3D, TransformAxes3D,
    ViewCoordinates,
};
pub use re_sdk_types::components::{self, Color, Radius, TextLogLevel};
pub use re_sdk_types::datatypes::{self, Quaternion};

/// The crates behind the names above.
pub mod external {
    pub use re_sdk::external::re_log_types;
    pub use re_sdk_types;
}
