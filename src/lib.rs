//! # poecal — local POE robot calibration with observability-driven pose selection
//!
//! poecal calibrates the local product-of-exponentials (local POE) kinematic model of a
//! serial robot (I.M. Chen et al. 2001) from measured end poses, and chooses small,
//! well-conditioned pose sets by maximising an observability index of the identification
//! Jacobian (Arifin et al., "Poses selection using genetic algorithm to improve the local
//! POE kinematics calibration").
//!
//! ## Conventions (used everywhere in this crate)
//! - **SI units** inside: metres, radians, seconds; timestamps are `i64` nanoseconds. Names
//!   carry units (`pos_m`, `rot_rad`, `t_ns`).
//! - **Twists and tangent vectors are ordered (v, ω)**: translation first, rotation second.
//! - A transform named `T_a_b` maps b-coordinates to a: x_a = R_a_b x_b + p_a_b.
//! - Local POE frames T_{i-1,i}(0), i = 1..n+1; joint i turns about / slides along the local
//!   z axis of the frame reached after T_{i-1,i}(0); the last frame is the tool.
//!
//! ## Modules
//! - [`lie`]: SO(3)/SE(3) `hat`, `vee`, `exp`, `log`, `adjoint`, `inverse`.
//! - [`model`]: the local POE model, its TOML file format and forward kinematics (eq. 1).
//! - [`identification`]: gross errors (eq. 5), identification Jacobian (eqs. 6, 12), the
//!   6D identifiable parameter set, the update (eq. 8) and deviation metrics (eqs. 9–11).
//! - [`measurement`]: measurement kinds (`pose`, `pose_twist`, `point`, `markers`): residuals,
//!   Jacobians and identifiable sets, closed-form registration, the calibration solver.
//! - [`observability`]: observability indices O1–O5 (eqs. 15–18) over information matrices.
//! - [`select`]: pose-selection strategies (GA, DETMAX, greedy, random, hybrid).
//! - [`sim`]: seeded simulation: building blocks and whole recorded sessions with hidden truth.
//! - [`ingest`]: stages `ingest` (validated log import, quarantine) and `poses` (dwells,
//!   tracker clock alignment, averaged poses).
//! - [`geometry`]: rigid fits and rotation averages (Umeyama, SO(3) projection, quaternion mean).
//! - [`table`]: Parquet/CSV I/O validated against `schemas/`; [`table::codec`] turns domain
//!   types into tables and back.
//! - [`catalog`]: where tables live (a run folder, the fleet's partitioned dataset).
//! - The leaf layer (no poecal imports): [`io`] (atomic writes, content hashes, `flock`
//!   locks), [`text`] (did-you-mean), [`num`] (positive-and-finite), [`textfile`] (reading hand-written files), [`runner`]
//!   (who runs, wall-clock times), [`progress`].
//! - [`stages`]: the stage kinds (typed params, named ports, a run function each);
//!   [`pipeline`]: pipeline files, the graph, the lock, the runner; [`fleet`]: many sessions.
//! - [`robot`]: URDF import, DH tables, calibrated URDF export.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod catalog;
pub mod fleet;
#[cfg(feature = "fuzzing")]
pub mod fuzzing;
pub mod geometry;
pub mod identification;
pub mod ingest;
pub mod io;
pub mod lie;
pub mod measurement;
pub mod model;
pub mod num;
pub mod observability;
pub mod pipeline;
pub mod plan;
pub mod progress;
pub mod report;
pub mod robot;
pub mod runner;
pub mod schema;
pub mod select;
pub mod sim;
pub mod stages;
pub mod table;
#[cfg(test)]
mod testkit;
pub mod text;
pub mod textfile;
#[cfg(feature = "viewer")]
pub mod viewer;
