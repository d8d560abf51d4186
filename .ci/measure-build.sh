#!/usr/bin/env bash
# usage: .ci/measure-build.sh COMMIT TAG -> fresh clone at COMMIT with warm dependencies (a copy
# of the build cache), then the times of `cargo build --release` and `cargo test --release
# --no-run`, and what they add to target/.
set -uo pipefail
C=$1; TAG=$2
REPO=$(git rev-parse --show-toplevel)
CACHE=${POECAL_CACHE:-/root/.cache/poecal/target}
D=/tmp/meas-$TAG; T=${CACHE}-meas-$TAG
rm -rf $D $T
git clone -q "$REPO" $D && git -C $D checkout -q $C
cp -a "$CACHE" $T
cd $D
s0=$(du -sm $T | cut -f1)
t0=$(date +%s.%N); CARGO_TARGET_DIR=$T cargo build --release -q > $D.build.log 2>&1; r1=$?; t1=$(date +%s.%N)
s1=$(du -sm $T | cut -f1)
CARGO_TARGET_DIR=$T cargo test --release --no-run -q > $D.test.log 2>&1; r2=$?; t2=$(date +%s.%N)
s2=$(du -sm $T | cut -f1)
nbin=$(ls $T/release/deps/ | grep -E '^[a-z_]+-[0-9a-f]{16}$' | wc -l)
echo "$TAG $C build_s=$(echo "$t1-$t0"|bc) rc=$r1 test_no_run_s=$(echo "$t2-$t1"|bc) rc=$r2 target_MB_build=+$((s1-s0)) target_MB_tests=+$((s2-s1))"
rm -rf $T $D
