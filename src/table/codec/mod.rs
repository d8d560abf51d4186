//! Table codecs: the one place where domain types become table columns and tables become
//! domain types again. Each codec writes exactly the columns of its schema in `schemas/`, in
//! order (a test checks every one), and its decoder validates a table against the schema
//! before reading it, so errors name the file, the row and the column.

pub mod columns;
pub mod compliance;
mod covariance;
mod cross_validation;
mod logs;
mod plan;
mod points;
mod poses;
mod results;
pub mod sockets;
mod summary;
pub mod table;

use crate::table::TableError;
use polars::prelude::{Column, DataFrame, Float64Chunked, Int64Chunked, IntoColumn};

/// A column that takes over `v`'s buffer (`Column::new` copies it: for the `joints` table of
/// an hour at 1 kHz, a second table's worth of fresh memory).
fn col_f64(name: &str, v: Vec<f64>) -> Column {
    Float64Chunked::from_vec(name.into(), v).into_column()
}

/// [`col_f64`] for i64.
fn col_i64(name: &str, v: Vec<i64>) -> Column {
    Int64Chunked::from_vec(name.into(), v).into_column()
}

pub use covariance::{
    LOW_WEIGHT, decode_parameter_covariance, encode_parameter_covariance, encode_pose_weights,
};
pub use cross_validation::encode_cross_validation;
pub use logs::{
    decode_dwell_poses, decode_joints, decode_tracker, encode_dwell_poses, encode_joints, encode_quarantine,
    encode_tracker,
};
pub use plan::{
    GridRow, PlanRow, decode_accepted, decode_plan, encode_candidates, encode_grid, encode_plan,
    encode_plan_parameters,
};
pub use points::{
    PointFrame, decode_marker_offsets, decode_measured_points, decode_tracker_points, encode_dwell_points,
    encode_marker_offsets, encode_measured_points, encode_tracker_points,
};
pub use poses::{
    GrossErrorRow, JointPoses, Registration, decode_calibrated_frames, decode_measurements, decode_pose_ids,
    encode_calibrated_frames, encode_gross_errors, encode_link_frames, encode_poses,
    encode_poses_with_torques, orientation_is_empty,
};
pub use results::{
    ErrorBar, SelectedSet, Table1Row, VerificationRow, VerificationSummary, decode_iterations, decode_table1,
    encode_history, encode_iterations, encode_parameters, encode_selection, encode_table1,
    encode_verification,
};
pub use summary::{BeforeAfter, RowState, RunSummary, SessionRow, SessionStatus};
pub use table::{ColumnValues, JointColumns, Table, joints_in};

use std::path::Path;

impl Table for Registration {
    const SCHEMA: &'static str = "registration";
    fn encode(&self) -> Result<DataFrame, TableError> {
        Registration::encode(self)
    }
    fn decode(df: &DataFrame, _: usize, path: &Path) -> Result<Self, TableError> {
        Registration::decode(df, path)
    }
}

impl Table for RunSummary {
    const SCHEMA: &'static str = "run_summary";
    fn encode(&self) -> Result<DataFrame, TableError> {
        RunSummary::encode(self)
    }
    fn decode(df: &DataFrame, _: usize, path: &Path) -> Result<Self, TableError> {
        RunSummary::decode(df, path)
    }
}

impl Table for VerificationSummary {
    const SCHEMA: &'static str = "verification_summary";
    fn encode(&self) -> Result<DataFrame, TableError> {
        VerificationSummary::encode(self)
    }
    fn decode(df: &DataFrame, _: usize, path: &Path) -> Result<Self, TableError> {
        VerificationSummary::decode(df, path)
    }
}

impl Table for JointPoses {
    const SCHEMA: &'static str = "joint_poses";
    fn encode(&self) -> Result<DataFrame, TableError> {
        JointPoses::encode(self)
    }
    fn decode(df: &DataFrame, n_joints: usize, path: &Path) -> Result<Self, TableError> {
        JointPoses::decode(df, n_joints, path)
    }
}

#[cfg(test)]
mod tests;
