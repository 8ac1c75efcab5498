#!/usr/bin/env bash
# Runs each fuzz target (all, or those in $TARGETS) for $SECS seconds, one at a time, nice 15; logs in fuzz/logs/<target>.log.
# Needs cargo-fuzz and a nightly toolchain; the corpus grows in corpus-work/ (minimise it into corpus/
# with `cargo +nightly fuzz cmin`), crashes land in artifacts/<target>/.
set -u
cd "$(dirname "$0")"
SECS=${SECS:-600}
for t in ${TARGETS:-config store serve sim_rollout bid_score checkpoint dataset}; do
  mkdir -p corpus-work/$t artifacts/$t
  cp -n corpus/$t/* corpus-work/$t/ 2>/dev/null
  start=$(date +%s)
  # The built binary itself (build first: cargo +nightly fuzz build -s none -a), so that editing the
  # sources during a campaign never rebuilds it.
  nice -n 15 target/x86_64-unknown-linux-gnu/release/$t corpus-work/$t \
    -rss_limit_mb=2048 -timeout=1 -max_total_time=$SECS -print_final_stats=1 \
    -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -artifact_prefix=artifacts/$t/ > logs/$t.log 2>&1
  echo "$t rc=$? wall=$(( $(date +%s) - start ))s" >> logs/summary.txt
done
echo done >> logs/summary.txt
