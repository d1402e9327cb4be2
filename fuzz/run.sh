#!/usr/bin/env bash
# Fuzzes each reader of untrusted input for a bounded time (default 60 s per target) and
# prints executions and findings per target. Needs the nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). Crashing inputs land in fuzz/artifacts/<target>/; copy them
# into crates/xrheo-core/tests/fuzz_regressions/<target>/ so the regression test keeps them.
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-60}"
targets=(tiff_stack dump config)
# Frames are capped at 512 MiB of samples (io::tiff), so 2.5 GB is a leak, not a big frame.
limits=(-rss_limit_mb=2560 -malloc_limit_mb=2560 -timeout=10)
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  log="artifacts/$t/last-run.log"
  status=0
  cargo +nightly fuzz run "$t" "corpus/$t" "seeds/$t" -- -max_total_time="$secs" \
    -artifact_prefix="artifacts/$t/" "${limits[@]}" >"$log" 2>&1 || status=$?
  runs=$(grep -oE 'Done [0-9]+ runs in [0-9]+ second' "$log" | tail -1 || true)
  crashes=$(find "artifacts/$t" -type f \( -name 'crash-*' -o -name 'oom-*' -o -name 'timeout-*' -o -name 'leak-*' \) | wc -l)
  echo "$t: ${runs:-no summary (see $log)}; exit $status; artifacts: $crashes"
done
