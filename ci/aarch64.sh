#!/usr/bin/env bash
# The bit-identity claim on a second architecture: builds the tests of undulate-core,
# undulate-analysis and undulate-sweep for aarch64 (Linux, glibc) and runs them under qemu-user,
# the fixed fingerprints of crates/undulate-sweep/tests/it/same_bits_everywhere.rs included.
#
# Needs rustup's aarch64-unknown-linux-gnu target (added here when missing), Debian's
# gcc-aarch64-linux-gnu and libc6-dev-arm64-cross (the linker and the target's C library) and
# qemu-user (`qemu-aarch64`); .ci/run installs them. Where the target or a tool cannot be had,
# it says what is missing and skips (exit 0), unless UNDULATE_REQUIRE_EXTERNAL=1.
#
#   bash ci/aarch64.sh                 # every test of the three crates
#   bash ci/aarch64.sh same_bits       # extra arguments go to the test binaries (a filter)
#   bash ci/aarch64.sh --no-run        # build the tests only (.ci/run builds them beside the
#                                      # x86-64 tests, then runs them here later)
#
# The build goes to its own target folder (target/aarch64-ci, or $UNDULATE_AARCH64_TARGET_DIR),
# so that it holds no lock on the workspace's and can run while the workspace's tests do. It
# links with lld where Debian's `lld` is installed, as the x86-64 build links with rust-lld.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
target=aarch64-unknown-linux-gnu

skip() {
  if [ "${UNDULATE_REQUIRE_EXTERNAL:-}" = 1 ]; then
    echo "error: aarch64 tests: $1" >&2
    exit 1
  fi
  echo "SKIPPED: aarch64 tests: $1"
  exit 0
}

if ! rustup target list --installed 2>/dev/null | grep -qx "$target"; then
  rustup target add "$target" >/dev/null 2>&1 || skip "rustup cannot install the $target target"
fi
command -v aarch64-linux-gnu-gcc >/dev/null || skip "no aarch64-linux-gnu-gcc (apt: gcc-aarch64-linux-gnu)"
command -v qemu-aarch64 >/dev/null || skip "no qemu-aarch64 (apt: qemu-user)"
sysroot=/usr/aarch64-linux-gnu
[ -e "$sysroot/lib/ld-linux-aarch64.so.1" ] || skip "no aarch64 C library in $sysroot (apt: libc6-dev-arm64-cross)"

export CARGO_TARGET_DIR="${UNDULATE_AARCH64_TARGET_DIR:-$PWD/target/aarch64-ci}"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
if command -v ld.lld >/dev/null; then
  # The cross gcc looks for its linker as `ld` in the folders given by -B.
  lld_dir="$CARGO_TARGET_DIR/lld"
  mkdir -p "$lld_dir"
  ln -sf "$(command -v ld.lld)" "$lld_dir/ld"
  export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUSTFLAGS="-C link-arg=-B$lld_dir"
fi
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L $sysroot"
# No debug information: the build is for running the tests once, and links much faster. The
# dependencies (arrow, parquet, plotters, ...) are built at opt-level 1, which halves their build;
# the workspace's own crates keep the release profile. Optimisation levels do not change results:
# Rust neither fuses multiply-adds nor reassociates floating point at any level.
export CARGO_PROFILE_RELEASE_DEBUG=0
# The fuzz tests check parsers, whose logic does not depend on the architecture, and run 256 or
# more cases each on x86-64; under emulation a sample of 32 cases each keeps them a smoke test.
export PROPTEST_CASES="${PROPTEST_CASES:-32}"
build=(cargo test --release --target "$target" --config 'profile.release.package."*".opt-level=1'
  -p undulate-core -p undulate-analysis -p undulate-sweep --lib --tests)
if [ "${1:-}" = --no-run ]; then
  "${build[@]}" --no-run
  exit 0
fi
echo "aarch64 tests under $(qemu-aarch64 --version | head -1)"
# The chaos toolkit's known-answer panel (tests/it/chaos_panel.rs) checks accuracy, not bits, and
# takes minutes natively: it runs on x86-64 only, not again under emulation. With --exact, each
# name below is a test's full path (a renamed test is no longer skipped: it runs here, slower).
panel=(lorenz_fine lorenz_coarse rossler_fine_clean rossler_fine_noisy rossler_coarse_clean
  rossler_coarse_noisy funnel_fine funnel_coarse henon logistic logistic_long_noisy ikeda
  hyperchaos_spectrum hyperchaos_verdict cycles_and_tori_are_not_chaos noisy_cycles_are_not_chaos
  noise_is_noise)
skips=()
for t in "${panel[@]}"; do skips+=(--skip "chaos_panel::$t"); done
# The same holds for the accuracy and behaviour tests below: each takes 10 s to 3 min under
# emulation (about half of the emulated run in all), checks tolerances rather than bits, and
# runs natively on x86-64. What they compute on aarch64 is pinned bit for bit by the fixed
# fingerprints of tests/it/same_bits_everywhere.rs (trajectories of each method and path, the
# elastic closed loop, metrics, ensemble, lesioned and noisy sweep rows), which run here.
slow=(
  chaos_panel::a_cycle_with_dynamical_noise_is_not_chaos
  chaos::multivariate::tests::lorenz_x_and_z_together_give_its_exponent
  closed_loop_lyapunov::both_methods_find_the_lorenz_exponent
  closed_loop_lyapunov::the_two_methods_agree_on_a_small_closed_loop
  closed_loop_rows::lesions_noise_and_engines_work_on_the_closed_loop
  fuzz_model::a_huge_pair_count_is_refused_not_an_abort
  gait::the_proprioceptive_rhythm_slows_and_its_wave_shortens_with_drag
  lyapunov::tests::the_tree_finds_the_neighbours_the_scan_finds
  lyapunov_defaults::lorenz_at_several_sampling_rates
  lyapunov_defaults::periodic_series_and_noise_are_not_chaos
  lyapunov_defaults::the_models_own_trace_is_periodic
  metrics_follow_the_model::a_sweep_over_muscle_sigma_gives_the_bending_of_analyze
  metrics_follow_the_model::every_key_that_feeds_a_metric_changes_the_sweep_row_as_it_changes_analyze
  online_metrics::online_metrics_agree_with_the_sampled_reference_locked_unlocked_and_lesioned
  online_rows::online_rows_agree_with_the_sampled_rows_locked_unlocked_and_lesioned
)
for t in "${slow[@]}"; do skips+=(--skip "$t"); done
"${build[@]}" -- --exact "${skips[@]}" "$@"
