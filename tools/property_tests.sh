#!/usr/bin/env bash
# The property tests with fresh random seeds and more cases than CI runs (CI uses a fixed seed).
# Usage: tools/property_tests.sh [CASES]   (default 2000 per property; release build)
set -euo pipefail
cd "$(dirname "$0")/.."
export PROPTEST_RNG_SEED=random PROPTEST_CASES="${1:-2000}"
cargo test --release -p ocp-runtime --test qp_vs_clarabel --test qp_dual_active_set \
    --test qp_active_set --test qp_soft_penalty
cargo test --release -p tray-transport --test trajectory_properties
