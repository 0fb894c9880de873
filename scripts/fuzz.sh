#!/usr/bin/env bash
# Runs each cargo-fuzz target (fuzz/, libFuzzer, needs the nightly toolchain and
# cargo-fuzz) for a bounded time: scripts/fuzz.sh SECONDS [TARGET...]. New inputs go to
# fuzz/corpus/<target>/ (git-ignored), the committed seeds fuzz/seeds/<target>/ are read;
# a crash stops the run and leaves its input in fuzz/artifacts/<target>/ (copy it to
# fuzz/regressions/<target>/ once fixed, so that tests/fuzz_seeds.rs keeps it fixed).
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:?usage: scripts/fuzz.sh SECONDS [TARGET...]}"
shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(solvers urdf config image multiview)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t"
  printf '\n==> fuzz %s for %ss\n' "$t" "$seconds"
  # -rss_limit_mb / -malloc_limit_mb: a 2 GiB allocation is a bug (the size limits are far
  # below it); -timeout: one input taking 10 s is a hang.
  cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
    -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -print_final_stats=1
done
