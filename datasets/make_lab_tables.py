"""Makes the "lab" sample sets — datasets/arm6-lab, mobile-lab, humanoid-lab and humanoid-compliant — shaped
like data sets another lab hands over: a URDF exported by xacro and one CSV of joint angles
and measurements, one row per pose. For each set, from its committed robot.urdf and
simulate.toml:

  1. (robot.urdf keeps what xacro leaves in an exported file: xacro text in comments and
     the xmlns:xacro declaration; from-urdf reads it as it is);
  2. model.toml: `poecal model from-urdf robot.urdf --base … --tip … [--tool …]`;
  3. (mobile-lab, humanoid-lab) plan.csv: the joint targets, drawn here uniformly from a
     box per joint with a seeded generator (simulate's home_deg / range_deg give every joint
     the same ±range and read a prismatic joint's value in degrees);
  4. `poecal simulate --config simulate.toml --out RAW` (raw controller and tracker logs and
     the hidden truth; truth.toml and truth_model.toml are copied into the set's folder);
  5. `poecal ingest` + `poecal poses` on RAW with a raw-log session file written there;
  6. poses.csv from RAW's `poses` table: an id, the joints by URDF name in the lab's column
     order (deg; a prismatic joint in mm), the position in mm, and for arm6-lab the
     orientation as a quaternion (x, y, z, w).

    cargo build --release
    python3 datasets/make_lab_tables.py [arm6-lab|mobile-lab|humanoid-lab|humanoid-compliant …]   # PyPI polars

POECAL (default: target/release/poecal, or $CARGO_TARGET_DIR/release/poecal) names the
binary, RAW_ROOT (default /tmp/poecal-lab-raw) the scratch folder of the raw logs. Run from
the repository root. Every step is deterministic: the same inputs give the same bytes.
"""
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import polars as pl

ROOT = Path(__file__).resolve().parent.parent
RAW_ROOT = Path(os.environ.get("RAW_ROOT", "/tmp/poecal-lab-raw"))


def poecal_bin():
    if "POECAL" in os.environ:
        return os.environ["POECAL"]
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return str(target / "release" / "poecal")


# The humanoid's chain (humanoid-lab, humanoid-compliant): a 2-joint torso, a 7-joint right arm.
HUMANOID_CHAIN = ["torso_yaw_joint", "torso_pitch_joint", "r_shoulder_pitch_joint",
                  "r_shoulder_roll_joint", "r_shoulder_yaw_joint", "r_elbow_joint",
                  "r_wrist_yaw_joint", "r_wrist_pitch_joint", "r_wrist_roll_joint"]

SETS = {
    "arm6-lab": {
        "base": "base_link",
        "tip": "tool0",
        # the T-Mac on an adapter on the gripper's side: 60 mm along x, 80 mm along z of tool0
        "tool": "0.06 0 0.08 0 0 0",
        "chain": ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                  "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
        # the UR driver's /joint_states order: alphabetical
        "csv_order": ["elbow_joint", "shoulder_lift_joint", "shoulder_pan_joint",
                      "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
        "rows": 23,
        "kind": "pose",
    },
    "mobile-lab": {
        "base": "base_link",
        "tip": "gripper_link",
        "tool": None,
        "chain": ["torso_lift_joint", "shoulder_pan_joint", "shoulder_lift_joint",
                  "upperarm_roll_joint", "elbow_flex_joint", "forearm_roll_joint",
                  "wrist_flex_joint", "wrist_roll_joint"],
        # the arm controller's joints, then the torso controller's
        "csv_order": ["shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint",
                      "elbow_flex_joint", "forearm_roll_joint", "wrist_flex_joint",
                      "wrist_roll_joint", "torso_lift_joint"],
        "rows": 34,
        "kind": "point",
        "plan": {
            "seed": 3401,
            "dwell_s": (1.5, 2.5),
            # per chain joint: (low, high); m for the torso, deg for the arm
            "box": [(0.05, 0.33), (-35.0, 15.0), (-45.0, 0.0), (10.0, 70.0), (35.0, 85.0),
                    (-60.0, 0.0), (20.0, 70.0), (-10.0, 50.0)],
        },
    },
    "humanoid-lab": {
        "base": "pelvis",
        "tip": "r_hand_link",
        "tool": None,
        "chain": HUMANOID_CHAIN,
        # alphabetical, as the lab's logger writes them
        "csv_order": sorted(HUMANOID_CHAIN),
        "rows": 61,
        "kind": "point",
        "plan": {
            "seed": 6101,
            "dwell_s": (1.5, 2.5),
            # per chain joint (deg): the torso moved by a few degrees, the arm by ±20°, and the
            # wrist held within a few degrees so that the marker plate kept facing the cameras
            # (what makes the set ill-conditioned)
            "box": [(2.0, 8.0), (8.0, 12.0), (-65.0, -25.0), (-35.0, -5.0), (-5.0, 35.0),
                    (-90.0, -50.0), (16.0, 24.0), (7.0, 13.0), (-8.0, -2.0)],
        },
    },
    # The humanoid-lab robot with joint compliance under the URDF's inertias (simulate.toml's
    # joint_compliance_rad_per_nm) and ~0.5 mm per pose: the set issue 29's compliance term is
    # for. Its URDF is humanoid-lab's.
    "humanoid-compliant": {
        "base": "pelvis",
        "tip": "r_hand_link",
        "tool": None,
        "chain": HUMANOID_CHAIN,
        "csv_order": sorted(HUMANOID_CHAIN),
        "rows": 60,
        "kind": "point",
        "plan": {
            "seed": 6201,
            "dwell_s": (1.5, 2.5),
            # per chain joint (deg): the torso and the arm over a wide range (the gravity
            # torques vary from pose to pose), the wrist within ±25° (the marker seen)
            "box": [(-10.0, 10.0), (0.0, 20.0), (-90.0, -10.0), (-40.0, 0.0), (-20.0, 40.0),
                    (-100.0, -30.0), (-25.0, 25.0), (-15.0, 30.0), (-25.0, 20.0)],
        },
    },
}


def run(args):
    print("+", " ".join(str(a) for a in args), flush=True)
    subprocess.run([str(a) for a in args], check=True, cwd=ROOT)


def write_plan(folder: Path, cfg):
    p = cfg["plan"]
    rng = random.Random(p["seed"])
    kinds = ["m" if name == "torso_lift_joint" else "deg" for name in cfg["chain"]]
    head = ["order", "pose_id"] + [f"q{i + 1}_{k}" for i, k in enumerate(kinds)] + ["dwell_s"]
    lines = [",".join(head)]
    for k in range(cfg["rows"]):
        q = [rng.uniform(lo, hi) for lo, hi in p["box"]]
        dwell = rng.uniform(*p["dwell_s"])
        cells = [str(k), str(k)] + [f"{x:.4f}" if u == "m" else f"{x:.3f}" for x, u in zip(q, kinds)]
        lines.append(",".join(cells + [f"{dwell:.3f}"]))
    (folder / "plan.csv").write_text("\n".join(lines) + "\n")


# Motion capture: noisier than a laser tracker per sample, so the dwell thresholds are wider
# (as in datasets/pa10-sim-markers/session.toml).
MOCAP_POSES = "\n[poses]\nmax_std_pos_m = 1e-3\noutlier_m = 3e-3\n"


def raw_session(raw: Path, folder: Path, cfg, n):
    joints = ", ".join(f'"q{i + 1}_deg"' for i in range(n))
    tracker = (
        'format = "tmac"\nposition = ["X_mm", "Y_mm", "Z_mm"]\nquaternion = ["Q0", "Q1", "Q2", "Q3"]\n'
        'quaternion_order = "wxyz"\n'
        if cfg["kind"] == "pose"
        else 'format = "smr1"\nposition = ["X_mm", "Y_mm", "Z_mm"]\n'
    )
    (raw / "session.toml").write_text(
        f'robot = "{folder.name}-raw"\nmodel = "{folder / "model.toml"}"\nrecorded_at = "2026-12-20"\n\n'
        f'[joints]\npath = "joints.csv"\ntime_column = "t_ns"\ntime_unit = "ns"\ncolumns = [{joints}]\n'
        f'angle_unit = "deg"\n\n[tracker]\npath = "tracker.csv"\n{tracker}time_column = "time_s"\n'
        'time_unit = "s"\nlength_unit = "mm"\nstatus_column = "status"\nok_status = [0]\n'
        + MOCAP_POSES * (cfg["kind"] == "point")
    )


def write_table(raw: Path, folder: Path, cfg):
    poses = pl.read_parquet(raw / "ingest" / "poses.parquet").sort("pose_id")
    if poses.height != cfg["rows"]:
        sys.exit(f"{folder.name}: poses found {poses.height} poses, the set needs {cfg['rows']}")
    col = {name: i + 1 for i, name in enumerate(cfg["chain"])}
    prismatic = {"torso_lift_joint"}
    head = ["id"] + [f"{n}" for n in cfg["csv_order"]] + ["x_mm", "y_mm", "z_mm"]
    if cfg["kind"] == "pose":
        head += ["qx", "qy", "qz", "qw"]
    lines = [",".join(head)]
    for p in poses.iter_rows(named=True):
        cells = [str(p["pose_id"] + 1)]
        for n in cfg["csv_order"]:
            q = p[f"q_{col[n]}"]
            cells.append(f"{q * 1e3:.3f}" if n in prismatic else f"{q * 57.29577951308232:.5f}")
        digits = 4 if cfg["kind"] == "pose" else 3  # laser tracker: 0.1 µm; motion capture: 1 µm
        cells += [f"{p[c] * 1e3:.{digits}f}" for c in ("x_m", "y_m", "z_m")]
        if cfg["kind"] == "pose":
            qw, qx, qy, qz = p["qw"], p["qx"], p["qy"], p["qz"]
            if qw < 0:
                qw, qx, qy, qz = -qw, -qx, -qy, -qz
            cells += [f"{v:.9f}" for v in (qx, qy, qz, qw)]
        lines.append(",".join(cells))
    (folder / "poses.csv").write_text("\n".join(lines) + "\n")
    print(f"{folder.name}: wrote poses.csv, {poses.height} rows")


def make(name):
    cfg = SETS[name]
    folder = ROOT / "datasets" / name
    raw = RAW_ROOT / name
    poecal = poecal_bin()
    urdf = folder / "robot.urdf"
    args = [poecal, "model", "from-urdf", urdf, "--base", cfg["base"],
            "--tip", cfg["tip"], "--name", f"{name}-nominal", "--out", folder / "model.toml"]
    if cfg["tool"]:
        args[8:8] = ["--tool", cfg["tool"]]
    run(args)
    if "plan" in cfg:
        write_plan(folder, cfg)
    if raw.exists():
        shutil.rmtree(raw)
    raw.mkdir(parents=True)
    run([poecal, "simulate", "--config", folder / "simulate.toml", "--out", raw])
    for f in ("truth.toml", "truth_model.toml"):
        shutil.copyfile(raw / f, folder / f)
    raw_session(raw, folder, cfg, len(cfg["chain"]))
    run([poecal, "ingest", "--session", raw / "session.toml", "--out", raw / "ingest"])
    run([poecal, "poses", "--session", raw / "session.toml", "--dir", raw / "ingest"])
    write_table(raw, folder, cfg)


if __name__ == "__main__":
    names = sys.argv[1:]
    for name in names or list(SETS):
        if name not in SETS:
            sys.exit(f"unknown set {name!r}; the sets are {', '.join(SETS)}")
        make(name)
