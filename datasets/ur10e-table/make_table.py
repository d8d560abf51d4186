"""Makes datasets/ur10e-table/poses.csv: the measured poses of the bundled UR10e session as
another tool would export them — one row per pose, joints by their URDF names in degrees,
the tracker position in mm and the orientation as roll-pitch-yaw in degrees (extrinsic
x-y-z, R = Rz(yaw) Ry(pitch) Rx(roll)). It needs the `poses` table of that session:

    poecal ingest --session datasets/ur10e-sim/session.toml --out /tmp/ur10e
    poecal poses  --session datasets/ur10e-sim/session.toml --dir /tmp/ur10e
    python3 datasets/ur10e-table/make_table.py /tmp/ur10e/poses.parquet   # PyPI polars, numpy

Rows 7 and 23 are damaged on purpose (a NaN joint, a non-unit rotation is impossible with
rpy, so a joint far outside its limits instead) to show the quarantine.
"""
import math
import sys

import numpy as np
import polars as pl

NAMES = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]


def rpy(qw, qx, qy, qz):
    w, x, y, z = qw, qx, qy, qz
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    return [math.degrees(roll), math.degrees(pitch), math.degrees(yaw)]


df = pl.read_parquet(sys.argv[1])
rows = []
for k, p in enumerate(df.iter_rows(named=True)):
    row = {"id": p["pose_id"]}
    for i, n in enumerate(NAMES):
        row[n] = round(math.degrees(p[f"q_{i + 1}"]), 6)
    row.update({"x_mm": round(p["x_m"] * 1e3, 4), "y_mm": round(p["y_m"] * 1e3, 4), "z_mm": round(p["z_m"] * 1e3, 4)})
    roll, pitch, yaw = rpy(p["qw"], p["qx"], p["qy"], p["qz"])
    row.update({"roll_deg": round(roll, 6), "pitch_deg": round(pitch, 6), "yaw_deg": round(yaw, 6)})
    rows.append(row)
rows[6]["elbow_joint"] = float("nan")
rows[22]["wrist_1_joint"] = 500.0
pl.DataFrame(rows).write_csv("datasets/ur10e-table/poses.csv")
print(f"wrote {len(rows)} rows")
