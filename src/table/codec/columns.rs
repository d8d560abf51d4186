//! Column-by-column table types for every schema without a domain codec (see
//! [`super::Table`]): a field per column, in the schema's order; `q` is the `q_{i}` family,
//! `tau` the optional `tau_{i}` one.

use super::table::{JointColumns, TorqueColumns, columns};

columns! {
    /// The `calibrated_frames` table, column by column (`schemas/calibrated_frames.toml`).
    CalibratedFrames = "calibrated_frames" {
        frame: Vec<i64>,
        name: Vec<String>,
        tx_m: Vec<f64>,
        ty_m: Vec<f64>,
        tz_m: Vec<f64>,
        qw: Vec<f64>,
        qx: Vec<f64>,
        qy: Vec<f64>,
        qz: Vec<f64>,
    }
    /// The `calibration_iterations` table, column by column (`schemas/calibration_iterations.toml`).
    CalibrationIterations = "calibration_iterations" {
        iteration: Vec<i64>,
        mean_pos_err_m: Vec<f64>,
        rms_pos_err_m: Vec<f64>,
        max_pos_err_m: Vec<f64>,
        mean_rot_err_rad: Vec<f64>,
        rms_rot_err_rad: Vec<f64>,
        max_rot_err_rad: Vec<f64>,
        step_norm: Vec<f64>,
        condition_number: Vec<f64>,
        cost: Vec<f64>,
        gradient: Vec<f64>,
        damping: Vec<f64>,
        status: Vec<String>,
        stop_test: Vec<String>,
    }
    /// The `cross_validation` table, column by column (`schemas/cross_validation.toml`).
    CrossValidation = "cross_validation" {
        candidate: Vec<String>,
        lambda: Vec<f64>,
        repeat: Vec<i64>,
        fold: Vec<i64>,
        n_params: Vec<i64>,
        n_train: Vec<i64>,
        n_test: Vec<i64>,
        train_mean_pos_err_m: Vec<f64>,
        train_mean_rot_err_rad: Vec<f64>,
        test_mean_pos_err_m: Vec<f64>,
        test_mean_rot_err_rad: Vec<f64>,
        chosen: Vec<bool>,
        fit_status: Vec<String>,
    }
    /// The `fk_poses` table, column by column (`schemas/fk_poses.toml`).
    FkPoses = "fk_poses" {
        pose_id: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        qw: Vec<f64>,
        qx: Vec<f64>,
        qy: Vec<f64>,
        qz: Vec<f64>,
    }
    /// The `frames` table, column by column (`schemas/frames.toml`).
    Frames = "frames" {
        pose_id: Vec<i64>,
        frame: Vec<i64>,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        qw: Vec<f64>,
        qx: Vec<f64>,
        qy: Vec<f64>,
        qz: Vec<f64>,
    }
    /// The `gross_errors` table, column by column (`schemas/gross_errors.toml`).
    GrossErrors = "gross_errors" {
        pose_id: Vec<i64>,
        l_vx: Vec<f64>,
        l_vy: Vec<f64>,
        l_vz: Vec<f64>,
        l_wx: Vec<f64>,
        l_wy: Vec<f64>,
        l_wz: Vec<f64>,
        err_pos_m: Vec<f64>,
        err_rot_rad: Vec<f64>,
    }
    /// The `joints` table, column by column (`schemas/joints.toml`).
    Joints = "joints" {
        t_ns: Vec<i64>,
        q: JointColumns,
        source_row: Vec<i64>,
    }
    /// The `joint_compliance` table, column by column (`schemas/joint_compliance.toml`; built
    /// and applied by [`super::compliance`]).
    JointCompliance = "joint_compliance" {
        joint: Vec<i64>,
        name: Vec<String>,
        compliance: Vec<f64>,
        std: Vec<f64>,
        estimated: Vec<bool>,
    }
    /// The `marker_offsets` table, column by column (`schemas/marker_offsets.toml`).
    MarkerOffsets = "marker_offsets" {
        marker: Vec<i64>,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        n_poses: Vec<i64>,
    }
    /// The `measured_points` table, column by column (`schemas/measured_points.toml`).
    MeasuredPoints = "measured_points" {
        pose_id: Vec<i64>,
        marker: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        frame: Vec<String>,
        tau: TorqueColumns,
    }
    /// The `measured_poses` table, column by column (`schemas/measured_poses.toml`).
    MeasuredPoses = "measured_poses" {
        pose_id: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        qw: Vec<f64>,
        qx: Vec<f64>,
        qy: Vec<f64>,
        qz: Vec<f64>,    tau: TorqueColumns,
    }
    /// The `paper_table1` table, column by column (`schemas/paper_table1.toml`).
    PaperTable1 = "paper_table1" {
        r#type: Vec<String>,
        source: Vec<String>,
        n_calibration_poses: Vec<i64>,
        calibration_pos_err_mm: Vec<f64>,
        calibration_rot_err_rad: Vec<f64>,
        verification_pos_err_mm: Vec<f64>,
        verification_rot_err_rad: Vec<f64>,
    }
    /// The `parameter_covariance` table, column by column (`schemas/parameter_covariance.toml`).
    ParameterCovariance = "parameter_covariance" {
        row: Vec<String>,
        col: Vec<String>,
        covariance: Vec<f64>,
        residual_pos_var_m2: Vec<f64>,
    }
    /// The `parameters` table, column by column (`schemas/parameters.toml`).
    Parameters = "parameters" {
        name: Vec<String>,
        frame: Vec<i64>,
        component: Vec<String>,
        value: Vec<f64>,
        std: Vec<Option<f64>>,
    }
    /// The `plan` table, column by column (`schemas/plan.toml`).
    Plan = "plan" {
        order: Vec<i64>,
        pose_id: Vec<i64>,
        q: JointColumns,
        move_s: Vec<f64>,
        arrive_s: Vec<f64>,
        dwell_s: Vec<f64>,
    }
    /// The `plan_candidates` table, column by column (`schemas/plan_candidates.toml`).
    PlanCandidates = "plan_candidates" {
        pose_id: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        distance_m: Vec<f64>,
        elevation_rad: Vec<f64>,
        incidence_rad: Vec<f64>,
        accepted: Vec<bool>,
        reason: Vec<String>,
    }
    /// The `plan_grid` table, column by column (`schemas/plan_grid.toml`).
    PlanGrid = "plan_grid" {
        pose_id: Vec<i64>,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        sigma_pos_m: Vec<f64>,
        selected: Vec<bool>,
    }
    /// The `plan_parameters` table, column by column (`schemas/plan_parameters.toml`).
    PlanParameters = "plan_parameters" {
        name: Vec<String>,
        frame: Vec<i64>,
        component: Vec<String>,
        std: Vec<f64>,
    }
    /// The `points` table, column by column (`schemas/points.toml`).
    Points = "points" {
        pose_id: Vec<i64>,
        marker: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        frame: Vec<String>,
        t_start_ns: Vec<i64>,
        t_end_ns: Vec<i64>,
        n_tracker_samples: Vec<i64>,
        std_pos_m: Vec<f64>,
        tau: TorqueColumns,
    }
    /// The `pose_weights` table, column by column (`schemas/pose_weights.toml`).
    PoseWeights = "pose_weights" {
        pose_id: Vec<i64>,
        weight: Vec<f64>,
        residual_norm: Vec<f64>,
        err_pos_m: Vec<f64>,
        weighted_down: Vec<bool>,
    }
    /// The `poses` table, column by column (`schemas/poses.toml`).
    Poses = "poses" {
        pose_id: Vec<i64>,
        t_start_ns: Vec<i64>,
        t_end_ns: Vec<i64>,
        q: JointColumns,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        qw: Vec<Option<f64>>,
        qx: Vec<Option<f64>>,
        qy: Vec<Option<f64>>,
        qz: Vec<Option<f64>>,
        n_joint_samples: Vec<i64>,
        n_tracker_samples: Vec<i64>,
        std_pos_m: Vec<f64>,
        std_rot_rad: Vec<f64>,
        tau: TorqueColumns,
    }
    /// The `quarantine` table, column by column (`schemas/quarantine.toml`).
    Quarantine = "quarantine" {
        source: Vec<String>,
        row: Vec<i64>,
        column: Vec<String>,
        reason: Vec<String>,
        raw: Vec<String>,
    }
    /// The `selection` table, column by column (`schemas/selection.toml`).
    Selection = "selection" {
        pose_id: Vec<i64>,
        rank: Vec<i64>,
        contribution: Vec<f64>,
        index: Vec<String>,
        index_label: Vec<String>,
        index_value: Vec<f64>,
        strategy: Vec<String>,
    }
    /// The `selection_history` table, column by column (`schemas/selection_history.toml`).
    SelectionHistory = "selection_history" {
        generation: Vec<i64>,
        best: Vec<f64>,
        mean: Vec<f64>,
        worst: Vec<f64>,
        evaluations: Vec<i64>,
        elapsed_s: Vec<Option<f64>>,
    }
    /// The `sessions` table, column by column (`schemas/sessions.toml`).
    Sessions = "sessions" {
        status: Vec<String>,
        reason: Vec<String>,
        stages_ran: Vec<i64>,
        n_poses: Vec<i64>,
        n_quarantined: Vec<i64>,
        dp_before_m: Vec<Option<f64>>,
        dp_after_m: Vec<Option<f64>>,
        dr_before_rad: Vec<Option<f64>>,
        dr_after_rad: Vec<Option<f64>>,
        verification_pos_std_m: Vec<Option<f64>>,
        verification_within_2sigma: Vec<Option<f64>>,
        index_value: Vec<Option<f64>>,
        poecal_version: Vec<String>,
        pipeline_hash: Vec<String>,
        wall_s: Vec<f64>,
        shard: Vec<Option<String>>,
        scheduler: Vec<Option<String>>,
        job_id: Vec<Option<String>>,
        task_id: Vec<Option<i64>>,
        restart_count: Vec<Option<i64>>,
        host: Vec<String>,
        pid: Vec<i64>,
        started_at_ns: Vec<i64>,
        finished_at_ns: Vec<i64>,
        run_id: Vec<String>,
        tables_state: Vec<String>,
        tables_run_id: Vec<Option<String>>,
    }
    /// The `sessions_history` table, column by column (`schemas/sessions_history.toml`).
    SessionsHistory = "sessions_history" {
        run_id: Vec<String>,
        started_at_ns: Vec<i64>,
        finished_at_ns: Vec<i64>,
        poecal_version: Vec<String>,
        pipeline_hash: Vec<String>,
        status: Vec<String>,
        reason: Vec<String>,
        tables_state: Vec<String>,
        tables_run_id: Vec<Option<String>>,
        host: Vec<String>,
        pid: Vec<i64>,
        job_id: Vec<Option<String>>,
        task_id: Vec<Option<i64>>,
    }
    /// The `socket_configs` table, column by column (`schemas/socket_configs.toml`).
    SocketConfigs = "socket_configs" {
        config_id: Vec<i64>,
        fixture: Vec<String>,
        socket: Vec<String>,
        mount: Vec<String>,
        q: JointColumns,
        source: Vec<String>,
        row: Vec<i64>,
    }
    /// The `socket_cross_validation` table, column by column (`schemas/socket_cross_validation.toml`).
    SocketCrossValidation = "socket_cross_validation" {
        candidate: Vec<String>,
        lambda: Vec<f64>,
        compliance: Vec<bool>,
        fold: Vec<i64>,
        held_out: Vec<String>,
        n_test: Vec<i64>,
        test_rms_m: Vec<f64>,
        heldout_rms_m: Vec<f64>,
        chosen: Vec<bool>,
    }
    /// The `socket_distances` table, column by column (`schemas/socket_distances.toml`).
    SocketDistances = "socket_distances" {
        fixture: Vec<String>,
        socket_a: Vec<String>,
        socket_b: Vec<String>,
        distance_m: Vec<f64>,
        sigma_m: Vec<f64>,
    }
    /// The `socket_mounts` table, column by column (`schemas/socket_mounts.toml`).
    SocketMounts = "socket_mounts" {
        mount: Vec<String>,
        dx_m: Vec<f64>,
        dy_m: Vec<f64>,
        dz_m: Vec<f64>,
    }
    /// The `socket_parameters` table, column by column (`schemas/socket_parameters.toml`).
    SocketParameters = "socket_parameters" {
        name: Vec<String>,
        value: Vec<f64>,
        std: Vec<f64>,
    }
    /// The `socket_verification` table, column by column (`schemas/socket_verification.toml`).
    SocketVerification = "socket_verification" {
        model: Vec<String>,
        set: Vec<String>,
        fixture: Vec<String>,
        item: Vec<String>,
        metric: Vec<String>,
        n: Vec<i64>,
        value_m: Vec<f64>,
    }
    /// The `tracker` table, column by column (`schemas/tracker.toml`).
    Tracker = "tracker" {
        t_ns: Vec<i64>,
        x_m: Vec<Option<f64>>,
        y_m: Vec<Option<f64>>,
        z_m: Vec<Option<f64>>,
        qw: Vec<Option<f64>>,
        qx: Vec<Option<f64>>,
        qy: Vec<Option<f64>>,
        qz: Vec<Option<f64>>,
        valid: Vec<bool>,
        source_row: Vec<i64>,
    }
    /// The `tracker_points` table, column by column (`schemas/tracker_points.toml`).
    TrackerPoints = "tracker_points" {
        t_ns: Vec<i64>,
        marker: Vec<i64>,
        x_m: Vec<f64>,
        y_m: Vec<f64>,
        z_m: Vec<f64>,
        source_row: Vec<i64>,
    }
    /// The `urdf_changes` table, column by column (`schemas/urdf_changes.toml`).
    UrdfChanges = "urdf_changes" {
        frame: Vec<i64>,
        frame_name: Vec<String>,
        urdf_joint: Vec<String>,
        parent_link: Vec<String>,
        child_link: Vec<String>,
        written: Vec<bool>,
        dx_mm: Vec<f64>,
        dy_mm: Vec<f64>,
        dz_mm: Vec<f64>,
        dpos_mm: Vec<f64>,
        drx_deg: Vec<f64>,
        dry_deg: Vec<f64>,
        drz_deg: Vec<f64>,
        drot_deg: Vec<f64>,
    }
    /// The `verification` table, column by column (`schemas/verification.toml`).
    Verification = "verification" {
        pose_id: Vec<i64>,
        set: Vec<String>,
        nominal_err_pos_m: Vec<f64>,
        nominal_err_rot_rad: Vec<f64>,
        calibrated_err_pos_m: Vec<f64>,
        calibrated_err_rot_rad: Vec<f64>,
        calibrated_pos_std_m: Vec<f64>,
    }
}
