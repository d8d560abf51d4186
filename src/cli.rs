//! Command-line arguments (clap derive). Units are in the option names and help texts.

use clap::{Arg, ArgAction, ArgMatches, Args, FromArgMatches, Parser, Subcommand};
use poecal::stages::params::{Check, ParamError, StageParams, cli_help};
use std::marker::PhantomData;
use std::path::PathBuf;

/// poecal: local POE robot calibration with observability-driven pose selection.
#[derive(Parser, Debug)]
#[command(name = "poecal", version, about, long_about = None)]
pub struct Cli {
    /// Only print warnings and errors (for cron).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// Print the process's peak resident memory (VmHWM) to stderr at exit (for benchmarks).
    #[arg(long, global = true, hide = true)]
    pub report_peak_memory: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a pipeline (default: `default`, the bundled session end to end; works from any folder).
    Run(RunArgs),
    /// List the stage kinds with their parameters and tables.
    Stages,
    /// What a run wrote: every table in a folder with rows, columns and metadata.
    Tables {
        /// Output folder, e.g. out/default.
        dir: PathBuf,
    },
    /// Calibration round trip on the bundled nominal PA-10: hidden errors, simulated tracker
    /// measurements, calibration, verification on unseen poses.
    Roundtrip(RoundtripArgs),
    /// Forward kinematics: model + joint_poses table -> fk_poses table.
    Fk(FkArgs),
    /// Iterative local POE calibration: model + measured_poses (6D) or measured_points
    /// (--measurement point|markers) -> calibrated model and calibration_iterations /
    /// parameters tables. Registers the measurement frame in closed form first.
    Calibrate(CalibrateArgs),
    /// Choose a pose set maximising an observability index.
    Select(SelectArgs),
    /// Simulate a recorded calibration session: raw joint and tracker logs (CSV) plus the
    /// hidden truth, from a session config (see datasets/pa10-sim/simulate.toml).
    Simulate(SimulateArgs),
    /// Simulate a ball-in-socket session (no tracker): one header-less CSV per fixture and
    /// socket (`{fixture}/{socket}.csv`, the MUKCa layout) plus the hidden truth, from a
    /// config (see datasets/panda-sockets/simulate.toml).
    SimulateSockets(SimulateSocketsArgs),
    /// Stage ingest alone: import a session's joint and tracker logs (as its session.toml
    /// declares them) into SI tables joints, tracker and quarantine.
    Ingest(IngestArgs),
    /// Stage poses alone: dwell windows, tracker clock offset/drift and one averaged pose per
    /// dwell, from the tables `poecal ingest` wrote.
    Poses(PosesArgs),
    /// Robot models in and out: from a URDF, from a DH table, calibrated model to URDF.
    Model(ModelArgs),
    /// Plan the next calibration session: measurable candidate poses in the session's cell,
    /// a selected set, a visiting order and OUT/plan.csv for the controller.
    Plan(PlanArgs),
    /// Benchmarks (wall time, throughput, quality) printed as tables.
    Bench(BenchArgs),
    /// ROS 2 bags: `poecal bag info BAG` lists a bag's topics with their message types and
    /// counts (what a session file's [joints] / [tracker] topic can name).
    Bag(BagArgs),
    /// Print the schema of a table (all tables when none is named).
    Schema {
        /// Table name, e.g. selection_history.
        table: Option<String>,
    },
    /// (internal) Read a Parquet file and exit: poecal reads the Parquet files a user hands
    /// it in such a child first, so that one that crashes the reader cannot crash poecal.
    #[command(hide = true, name = "check-parquet")]
    CheckParquet { file: PathBuf },
}

#[derive(Args, Debug)]
pub struct RoundtripArgs {
    /// Nominal model file.
    #[arg(long, default_value = "datasets/models/pa10.toml")]
    pub model: PathBuf,
    /// Seed of the hidden errors, poses and noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of random calibration poses (the paper's Experiment 1: 50).
    #[arg(long, default_value_t = 50)]
    pub poses: usize,
    /// Number of random verification poses (the paper: 60).
    #[arg(long, default_value_t = 60)]
    pub verify: usize,
    /// Joint range around the home pose (deg), the paper's laser-tracker constraint.
    #[arg(long, default_value_t = 15.0)]
    pub range_deg: f64,
    /// Hidden geometric error per translational component of every frame (m, 1 sigma).
    #[arg(long, default_value_t = 0.002)]
    pub frame_error_m: f64,
    /// Hidden geometric error per rotational component of every frame (rad, 1 sigma).
    #[arg(long, default_value_t = 0.002)]
    pub frame_error_rad: f64,
    /// Tracker position noise per axis (m); 0 for exact measurements.
    #[arg(long, default_value_t = 15e-6)]
    pub noise_pos_m: f64,
    /// Tracker orientation noise per axis (deg); 0 for exact measurements.
    #[arg(long, default_value_t = 0.01)]
    pub noise_rot_deg: f64,
    /// Output folder for the calibrated model and tables.
    #[arg(long, default_value = "out/roundtrip")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Pipeline file, or the name of a bundled pipeline: default, paper, ur10, nightly
    /// (pipelines/NAME.toml here, else the copy built into poecal).
    #[arg(default_value = "default")]
    pub pipeline: PathBuf,
    /// Output folder (default: out/<pipeline name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a stage parameter: --set select.index=O1 (repeatable).
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    pub set: Vec<String>,
    /// Run every stage, whatever the lock file says.
    #[arg(long)]
    pub force: bool,
    /// Run this stage and everything downstream of it.
    #[arg(long)]
    pub from: Option<String>,
    /// Rerun recording: save:PATH, spawn (start a viewer), connect[:URL] (a running viewer)
    /// or off. Default: OUT/recording.rrd when poecal is built with the `viewer` feature.
    #[arg(long, value_name = "SINK")]
    pub rerun: Option<String>,
    /// Run on this session.toml instead of the pipeline's `session`.
    #[arg(long, conflicts_with = "sessions")]
    pub session: Option<PathBuf>,
    /// Run the pipeline once per session below this folder (every folder with a
    /// session.toml) into one Hive-partitioned dataset under --out.
    #[arg(long)]
    pub sessions: Option<PathBuf>,
    /// Sessions processed in parallel (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Process only shard K of N (0-based K; stable hash of robot/date/session).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// An output folder or fleet session another run holds (OUT/run.flock, OUT/_runs/…):
    /// wait (a fleet does the other sessions first) or skip (a single run refuses with an
    /// error naming the holder; a fleet leaves the session to it, status busy).
    #[arg(long, value_name = "wait|skip", default_value = "wait")]
    pub if_locked: poecal::fleet::IfLocked,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Session config (TOML). Every key has a default; units are in the key names
    /// (n_poses, joint_rate_hz, tracker_rate_hz, dwell_s, range_deg, frame_trans_std_m,
    /// tool_rot_std_rad, compliance_rad_per_nm, encoder_noise_deg, tracker_format =
    /// tmac|smr3|smr1|markers, tracker_distance_m, tracker_pos_noise_um, tracker_rot_noise_deg,
    /// tracker_rot_dwell_noise_deg, smr1_offset_mm, markers_mm, marker_noise_mm,
    /// marker_occlusions_per_min, clock_offset_ms, clock_drift_ppm, dropouts_per_min,
    /// outlier_probability, outlier_mm, ...).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder (default: the config's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the config's number of dwell poses.
    #[arg(long)]
    pub poses: Option<usize>,
    /// How to write the logs: `csv` (joints.csv, tracker.csv) or `mcap` (a ROS 2 bag,
    /// session.mcap: JointState with two extra gripper joints, PoseStamped or PointStamped;
    /// and its session.toml). tmac and smr1 trackers only for mcap.
    #[arg(long, default_value = "csv", value_parser = ["csv", "mcap"])]
    pub format: String,
}

#[derive(Args, Debug)]
pub struct SimulateSocketsArgs {
    /// Simulation config (TOML; keys with their units: seed, urdf, base, tip,
    /// frame_trans_std_m, frame_rot_std_rad, joint_compliance_rad_per_nm, play_mm,
    /// encoder_noise_deg, cone_deg, distance_mm, distance_sigma_mm, [[fixture]] name,
    /// first_socket_mm, yaw_deg, configs; mounts, mount_offset_mm).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder (default: the config's folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BagArgs {
    #[command(subcommand)]
    pub what: BagCommand,
}

#[derive(Subcommand, Debug)]
pub enum BagCommand {
    /// A bag's files, topics (message type, schema and message encoding, message count) and
    /// time span; damage (a truncated file, a bad chunk) is reported with what was read.
    Info {
        /// An .mcap file or a rosbag2 folder (metadata.yaml and its split files).
        bag: PathBuf,
    },
}

#[derive(Args, Debug)]
pub struct IngestArgs {
    /// The session's session.toml (log files, column mapping, units, model).
    #[arg(long)]
    pub session: PathBuf,
    /// Output folder: joints.parquet, tracker.parquet, quarantine.parquet.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct PosesArgs {
    /// The session's session.toml (model and [poses] parameters).
    #[arg(long)]
    pub session: PathBuf,
    /// Folder with joints.parquet and tracker.parquet; poses.parquet and
    /// poses_quarantine.parquet are written here too.
    #[arg(long)]
    pub dir: PathBuf,
    /// The parameters of stage `poses` (unset: the session's [poses] values).
    #[command(flatten)]
    pub params: StageFlags<poecal::stages::poses::PosesStageParams>,
}

#[derive(Args, Debug)]
pub struct FkArgs {
    /// Model file (TOML, schemas/model.toml).
    #[arg(long)]
    pub model: PathBuf,
    /// joint_poses table (.parquet or .csv): pose_id, q_1..q_n (rad / m).
    #[arg(long)]
    pub joints: PathBuf,
    /// Output fk_poses table (.parquet or .csv).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Starting (nominal) model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Measurements (.parquet or .csv): for --measurement pose / pose_twist a measured_poses
    /// table (pose_id, q_1..q_n, x_m, y_m, z_m, qw, qx, qy, qz); for point / markers a
    /// measured_points table (pose_id, marker, q_1..q_n, x_m, y_m, z_m, frame; marker may be
    /// omitted for a single point, frame for points in the base frame). What the table holds
    /// is its schema's to say: the one a Parquet file records (poecal writes it in the
    /// metadata), else --schema, else the one the measurement kind reads.
    #[arg(long)]
    pub poses: PathBuf,
    /// The schema of --poses when the file records none (a CSV, another tool's Parquet):
    /// measured_poses or measured_points (`poecal schema` lists them).
    #[arg(long)]
    pub schema: Option<String>,
    /// Output calibrated model (TOML).
    #[arg(long)]
    pub out_model: PathBuf,
    /// Output calibrated marker offsets (marker_offsets table; --measurement markers).
    #[arg(long)]
    pub out_markers: Option<PathBuf>,
    /// Output calibration_iterations table (.parquet or .csv).
    #[arg(long)]
    pub iterations: Option<PathBuf>,
    /// Output parameters table (.parquet or .csv).
    #[arg(long)]
    pub parameters: Option<PathBuf>,
    /// Output parameter_covariance table (for `poecal verify`-style error bars).
    #[arg(long)]
    pub covariance: Option<PathBuf>,
    /// Output cross_validation table (with --cv-folds).
    #[arg(long)]
    pub cross_validation: Option<PathBuf>,
    /// Output pose_weights table (with --loss huber or cauchy).
    #[arg(long)]
    pub pose_weights: Option<PathBuf>,
    /// The parameters of stage `calibrate`.
    #[command(flatten)]
    pub params: StageFlags<poecal::stages::calibrate::CalibrateParams>,
}

#[derive(Args, Debug)]
pub struct SelectArgs {
    /// Model file at which the identification Jacobians are evaluated.
    #[arg(long)]
    pub model: PathBuf,
    /// Candidate pool: any table with pose_id, q_1..q_n (joint_poses, measured_poses,
    /// measured_points for --measurement point|markers, ...). Its measurements are used (the
    /// frame registered first) when its schema has them: the schema a Parquet file records,
    /// else --schema, else joint_poses (joint values only).
    #[arg(long)]
    pub poses: PathBuf,
    /// The schema of --poses when the file records none (a CSV, another tool's Parquet):
    /// e.g. measured_poses or measured_points (`poecal schema` lists them).
    #[arg(long)]
    pub schema: Option<String>,
    /// Output selection table (.parquet or .csv).
    #[arg(long)]
    pub out_selection: PathBuf,
    /// Output selection_history table (.parquet or .csv).
    #[arg(long)]
    pub out_history: Option<PathBuf>,
    /// The parameters of stage `select`.
    #[command(flatten)]
    pub params: StageFlags<poecal::stages::select::SelectParams>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Subcommand, Debug)]
pub enum BenchWhat {
    /// A simulated fleet (robots × days of small sessions) through pipelines/nightly.toml:
    /// first full run, no-change rerun, and --jobs 1 vs --jobs 2.
    Fleet(BenchFleetArgs),
    /// Ingest + poses on a simulated long session (default: 1 hour, joint log and tracker at
    /// 1 kHz): wall time, CSV throughput and peak memory of each stage (run as child processes).
    Ingest(BenchIngestArgs),
    /// Pose selection in the paper configuration: pool of random PA-10 poses within ±15° of
    /// home, L = 20, GA population 200 × 200 generations; O1–O5; GA, DETMAX, hybrid, random.
    Select(BenchSelectArgs),
    /// Planning a session: candidate pool under the cell's constraints, the paper's GA
    /// choosing L poses, ordering and predicted uncertainty, each stage timed (in process).
    Plan(BenchPlanArgs),
    /// Measurement kinds against the hidden truth: the bundled 1-SMR and marker sessions vs
    /// their floors, and `pose` vs `pose_twist` on a 6D session with 0.3° orientation error
    /// per pose and about 2 mm of unmodelled error.
    Kinds(BenchKindsArgs),
    /// Held-out accuracy on small sets (15, 20, 30 poses) of simulated sessions with low and
    /// paper-like unmodelled errors: full fit, each named candidate, MAP, cross-validated.
    Accuracy(BenchAccuracyArgs),
    /// The defaults of `poecal calibrate` against a grid of tuned settings on pose-table
    /// sessions, held out by a 3-fold split of the rows: held-out error, iterations, status.
    Defaults(BenchDefaultsArgs),
    /// A ball-in-socket session held out by fixture position: nominal, the default, the
    /// anchor's objective (every parameter, fixed regulariser) and a grid of fixed settings;
    /// then 8 / 12 / 20 configurations per socket, at random and by the selector.
    Sockets(BenchSocketsArgs),
}

#[derive(Args, Debug)]
pub struct BenchSocketsArgs {
    /// The socket session (session.toml with a [sockets] section).
    #[arg(long, default_value = "datasets/panda-sockets/session.toml")]
    pub session: PathBuf,
    /// Configurations per socket to compare.
    #[arg(long, value_delimiter = ',', default_values_t = [8usize, 12, 20])]
    pub sizes: Vec<usize>,
    /// Random draws per size.
    #[arg(long, default_value_t = 5)]
    pub draws: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The anchor's fixed regulariser λ (rows weighted by the play; every frame component).
    #[arg(long, default_value_t = 1.0)]
    pub anchor_lambda: f64,
}

#[derive(Args, Debug)]
pub struct BenchDefaultsArgs {
    /// Measurement-table sessions (session.toml with a [measurements] section).
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = ["datasets/arm6-lab/session.toml".to_string(), "datasets/mobile-lab/session.toml".to_string(), "datasets/humanoid-lab/session.toml".to_string()]
    )]
    pub sessions: Vec<String>,
    /// Outer folds of the held-out check (fold k holds out rows i mod folds = k).
    #[arg(long, default_value_t = 3)]
    pub outer_folds: usize,
    /// Also score a variant of the default: cross-validation repeats (default procedure: 1).
    #[arg(long)]
    pub variant_repeats: Option<usize>,
    /// Also score a variant of the default: multiples of σ̂² in the λ grid (default
    /// procedure: 2; 0 = plain least squares).
    #[arg(long, value_delimiter = ',')]
    pub variant_factors: Option<Vec<f64>>,
    /// Also score a variant of the default: folds.
    #[arg(long)]
    pub variant_folds: Option<usize>,
    /// Also score a variant of the default: with (true) or without (false) joint compliance
    /// among the cross-validated settings (default procedure: with, for a model with inertias).
    #[arg(long)]
    pub variant_compliance: Option<bool>,
}

#[derive(Args, Debug)]
pub struct BenchAccuracyArgs {
    /// Scratch folder (removed afterwards unless --keep).
    #[arg(long, default_value = "out/bench-accuracy")]
    pub dir: PathBuf,
    #[arg(long)]
    pub keep: bool,
    /// Sessions (robots) per error level; seeds seed, seed+1, …
    #[arg(long, default_value_t = 3)]
    pub seeds: usize,
    #[arg(long, default_value_t = 41)]
    pub seed: u64,
    /// Dwell poses per session.
    #[arg(long, default_value_t = 80)]
    pub poses: usize,
    /// Training-set sizes.
    #[arg(long, value_delimiter = ',', default_values_t = [15usize, 20, 30, 50])]
    pub sizes: Vec<usize>,
    /// Random training sets per session and size.
    #[arg(long, default_value_t = 3)]
    pub sets: usize,
    /// Cross-validation folds.
    #[arg(long, default_value_t = 10)]
    pub cv_folds: usize,
    /// Repeats of the k-fold split.
    #[arg(long, default_value_t = 1)]
    pub cv_repeats: usize,
    /// Cross-validation rule: min or one_se.
    #[arg(long, default_value = "min")]
    pub cv_rule: String,
    /// Prior 1σ of the link frames (m and rad; the stage's prior_link_m / prior_link_rad).
    #[arg(long, default_value_t = 0.01)]
    pub prior_link: f64,
    /// Prior strength of the `map` column (the full set with the default prior).
    #[arg(long, default_value_t = 1e-6)]
    pub map_lambda: f64,
    /// Prior strengths cross-validation chooses among.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0f64, 3e-7, 1e-6, 3e-6])]
    pub cv_lambdas: Vec<f64>,
}

#[derive(Args, Debug)]
pub struct BenchPlanArgs {
    /// The planning session (a session.toml with `cell = …`).
    #[arg(long, default_value = "datasets/pa10-cell/session.toml")]
    pub session: PathBuf,
    /// Accepted candidates.
    #[arg(long, default_value_t = 5000)]
    pub candidates: usize,
    /// Poses per set.
    #[arg(long, default_value_t = 20)]
    pub poses_per_set: usize,
    /// Timed repetitions (the minimum and median are reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
}

#[derive(Args, Debug)]
pub struct BenchKindsArgs {
    /// Scratch folder (removed afterwards unless --keep).
    #[arg(long, default_value = "out/bench-kinds")]
    pub dir: PathBuf,
    #[arg(long)]
    pub keep: bool,
    /// Seed of the 6D session.
    #[arg(long, default_value_t = 31)]
    pub seed: u64,
    /// Dwell poses of the 6D session.
    #[arg(long, default_value_t = 120)]
    pub poses: usize,
    /// Orientation error per pose of the 6D sensor (deg, 1σ per axis).
    #[arg(long, default_value_t = 0.3)]
    pub rot_noise_deg: f64,
    /// Joint compliance of the 6D session (rad/(N·m); 3e-4 gives a floor of about 2 mm).
    #[arg(long, default_value_t = 3e-4)]
    pub compliance_rad_per_nm: f64,
    /// Hold-out splits (split seeds 1..N).
    #[arg(long, default_value_t = 3)]
    pub splits: u64,
    /// Poses held out per split.
    #[arg(long, default_value_t = 30)]
    pub verify: usize,
}

#[derive(Args, Debug)]
pub struct BenchFleetArgs {
    #[arg(long, default_value_t = 3)]
    pub robots: usize,
    #[arg(long, default_value_t = 20)]
    pub days: usize,
    /// Dwell poses per session.
    #[arg(long, default_value_t = 40)]
    pub poses: usize,
    /// Scratch folder (removed afterwards unless --keep).
    #[arg(long, default_value = "out/bench-fleet")]
    pub dir: PathBuf,
    #[arg(long)]
    pub keep: bool,
}

#[derive(Args, Debug)]
pub struct BenchIngestArgs {
    /// Session length (s).
    #[arg(long, default_value_t = 3600.0)]
    pub duration_s: f64,
    /// Joint log and tracker rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Scratch folder for the generated logs and tables (removed afterwards unless --keep).
    #[arg(long, default_value = "out/bench-ingest")]
    pub dir: PathBuf,
    /// Keep the generated files.
    #[arg(long)]
    pub keep: bool,
    /// `mcap`: also write the session as a ROS 2 bag (JointState + PoseStamped, zstd chunks)
    /// and ingest both in the same run: rows per second and peak memory of each path.
    #[arg(long, default_value = "csv", value_parser = ["csv", "mcap"])]
    pub format: String,
    /// `mcap`: rounds of (CSV, bag) ingests, in alternating order; the verdict is the median
    /// over rounds of each round's bag / CSV ratio (two runs minutes apart on a shared machine
    /// differ by more than the two paths do).
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
}

#[derive(Args, Debug)]
pub struct BenchSelectArgs {
    /// Candidate pool size.
    #[arg(long, default_value_t = 1000)]
    pub pool: usize,
    /// Poses per set.
    #[arg(long, default_value_t = 20)]
    pub poses_per_set: usize,
    /// Timed repetitions per strategy and index (the minimum and median are reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Random sets drawn for the baseline mean.
    #[arg(long, default_value_t = 1000)]
    pub random_sets: usize,
    /// Seed of the pool and the strategies.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Model file.
    #[arg(long, default_value = "datasets/models/pa10.toml")]
    pub model: PathBuf,
    /// Only these strategies (comma-separated: ga, detmax, hybrid, greedy).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// The measurement kind whose Jacobian blocks the pool holds: pose_twist (the paper's K),
    /// pose, point (an SMR 80 mm off the flange axis) or markers (three markers).
    #[arg(long, default_value = "pose_twist")]
    pub measurement: poecal::measurement::MeasurementKind,
    /// Scale instead: for each pool size, time and peak memory of the set-up and of the
    /// default strategy's selection (and the GA's up to --scale-ga-max), each in a child.
    #[arg(long, value_delimiter = ',')]
    pub pools: Vec<usize>,
    /// Largest pool the GA is run on in the scale bench.
    #[arg(long, default_value_t = 100_000)]
    pub scale_ga_max: usize,
    /// (internal) one scale measurement in this process: pool size and strategy.
    #[arg(long, hide = true, num_args = 2, value_names = ["N", "STRATEGY"])]
    pub scale_child: Vec<String>,
}

/// `poecal model` arguments.
#[derive(Args, Debug)]
pub struct ModelArgs {
    #[command(subcommand)]
    pub what: ModelWhat,
}

#[derive(Subcommand, Debug)]
pub enum ModelWhat {
    /// Import the chain BASE → TIP of a URDF as a local POE model (revolute, continuous,
    /// prismatic joints with any axis; fixed joints folded in).
    FromUrdf {
        /// The URDF file (expand a .xacro first: `xacro robot.urdf.xacro > robot.urdf`).
        urdf: PathBuf,
        /// Base link of the chain (`universe`, Pinocchio's name, means the URDF's root link).
        #[arg(long)]
        base: String,
        /// Tip link of the chain (e.g. tool0 or the flange).
        #[arg(long)]
        tip: String,
        /// Tool offset after the tip: "x y z roll pitch yaw" (m, rad; R = Rz(yaw) Ry(pitch) Rx(roll)).
        #[arg(long, value_name = "X Y Z R P Y")]
        tool: Option<String>,
        /// Model name (default: the URDF's robot name).
        #[arg(long)]
        name: Option<String>,
        /// Take the mass properties from another description of the same arm (a vendor
        /// URDF with `<inertial>`s), matched by joint name: what joint compliance under
        /// gravity needs when the URDF itself has no masses.
        #[arg(long, value_name = "URDF")]
        inertias: Option<PathBuf>,
        /// Output model file (TOML, schemas/model.toml).
        #[arg(long)]
        out: PathBuf,
    },
    /// Build a model from a DH table (TOML or CSV; columns name, kind, a_m|a_mm,
    /// alpha_deg|alpha_rad, d_m|d_mm, theta_deg|theta_rad, lower_*/upper_* with units).
    FromDh {
        /// The table (.toml with [[joint]] entries, or .csv).
        table: PathBuf,
        /// standard: Rz(θ+q) Tz(d) Tx(a) Rx(α); modified (Craig): Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ+q) Tz(d).
        #[arg(long)]
        convention: String,
        /// Tool offset after the last frame: "x y z roll pitch yaw" (m, rad).
        #[arg(long, value_name = "X Y Z R P Y")]
        tool: Option<String>,
        /// Model name (default: the table's `name`, else the file name).
        #[arg(long)]
        name: Option<String>,
        /// Output model file (TOML).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write a calibrated model as a URDF: into the original URDF (--template; only the
    /// chain's joint origins change) or as a new kinematic URDF (axes along local z).
    ToUrdf {
        /// Calibrated model (.toml), or a calibrated_frames table (.parquet/.csv) with --model.
        calibrated: PathBuf,
        /// The nominal model, when CALIBRATED is a calibrated_frames table.
        #[arg(long)]
        model: Option<PathBuf>,
        /// The original URDF: everything but the chain's joint origins is kept byte for byte.
        #[arg(long)]
        template: Option<PathBuf>,
        /// Leave the tool frame (the fixed joints after the last moving joint) as it was: its
        /// correction also contains the measuring target's mounting error.
        #[arg(long)]
        keep_tip: bool,
        /// Per-joint changes relative to the template (.parquet or .csv; default:
        /// OUT_STEM_changes.parquet next to --out). Needs --template.
        #[arg(long)]
        changes: Option<PathBuf>,
        /// The calibration's joint compliances (a joint_compliance table), when CALIBRATED is
        /// a calibrated_frames table (default: compliance.parquet beside it, if it exists).
        /// A URDF cannot hold them: they go to OUT_STEM_compliance.toml next to --out.
        #[arg(long)]
        compliance: Option<PathBuf>,
        /// Output URDF.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `poecal plan` arguments.
#[derive(Args, Debug)]
pub struct PlanArgs {
    /// The planning pipeline.
    #[arg(long, default_value = "pipelines/plan.toml")]
    pub pipeline: PathBuf,
    /// Plan for this session (a session.toml with `cell = …`) instead of the pipeline's.
    #[arg(long)]
    pub session: Option<PathBuf>,
    /// Output folder (default: out/<pipeline name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a stage parameter, e.g. --set select.poses_per_set=30 (repeatable).
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    pub set: Vec<String>,
}

/// A stage kind's parameters as command-line flags, one `--name` per parameter of its
/// [`StageParams::docs`] (each optional: unset keeps the default), so the library's stage
/// kinds declare no command-line types.
#[derive(Clone, Debug)]
pub struct StageFlags<P> {
    /// The flags given, as the TOML values of a pipeline's `params`.
    given: toml::Table,
    _params: PhantomData<P>,
}

impl<P: StageParams + Check> StageFlags<P> {
    /// The parameters: defaults overridden by the flags given, then checked.
    pub fn into_params(self) -> Result<P, ParamError> {
        P::from_table(&self.given)
    }
}

/// A list parameter (`Vec<…>`) takes its flag once per element.
fn is_list(type_name: &str) -> bool {
    type_name.starts_with("Vec<") || type_name.starts_with("Vec <")
}

/// A flag's text as a TOML value: a number, boolean or array as written, anything else a
/// string (`--strategy ga`).
fn flag_value(text: &str) -> toml::Value {
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

impl<P: StageParams + Check> Args for StageFlags<P> {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        P::docs().into_iter().fold(cmd, |cmd, d| {
            let arg = Arg::new(d.name)
                .long(d.name.replace('_', "-"))
                .value_name(d.name.to_uppercase())
                .help(cli_help::<P>(d.name, d.help))
                // A negative number is a value (the parameter's check names it), not a flag.
                .allow_negative_numbers(true)
                .action(if is_list(d.type_name) {
                    ArgAction::Append
                } else {
                    ArgAction::Set
                });
            cmd.arg(arg)
        })
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl<P: StageParams + Check> FromArgMatches for StageFlags<P> {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut given = toml::Table::new();
        for d in P::docs() {
            let Some(values) = m.get_many::<String>(d.name) else {
                continue;
            };
            let mut values: Vec<toml::Value> = values.map(|v| flag_value(v)).collect();
            let value = if is_list(d.type_name) {
                toml::Value::Array(values)
            } else {
                values.remove(0)
            };
            given.insert(d.name.to_string(), value);
        }
        Ok(StageFlags {
            given,
            _params: PhantomData,
        })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Parser, Debug)]
    struct Demo {
        #[command(flatten)]
        params: StageFlags<poecal::stages::select::SelectParams>,
    }

    #[test]
    fn stage_flags_override_defaults_and_errors_name_the_parameter() {
        let d = Demo::try_parse_from(["demo", "--strategy", "greedy", "--poses-per-set", "12"]).unwrap();
        let p = d.params.into_params().unwrap();
        let default = poecal::stages::select::SelectParams::default();
        assert_eq!(p.poses_per_set, 12);
        assert_ne!(p.strategy, default.strategy);
        assert_eq!(p.seed, default.seed);
        let d = Demo::try_parse_from(["demo", "--weight-position", "-1"]).unwrap();
        let e = d.params.into_params().unwrap_err();
        assert_eq!(e.name, "weight_position");
        assert!(Demo::try_parse_from(["demo", "--no-such-flag", "1"]).is_err());
    }

    #[test]
    fn poses_flags_show_the_session_defaults_from_their_one_declaration() {
        use poecal::stages::poses::PosesStageParams;
        let d = poecal::ingest::poses::PosesParams::default();
        let help = cli_help::<PosesStageParams>("min_dwell_s", "shortest dwell (s)");
        assert_eq!(
            help,
            format!(
                "shortest dwell (s) [default: the session's [poses] min_dwell_s, else {:?}]",
                d.min_dwell_s
            )
        );
    }
}
