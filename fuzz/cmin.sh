#!/usr/bin/env bash
# Minimises each target's grown corpus (corpus-work/<target>, from run.sh) into corpus/<target>: the
# smallest set of inputs with the same coverage (libFuzzer's -merge=1), with the built binaries.
set -eu
cd "$(dirname "$0")"
for t in ${TARGETS:-config store serve sim_rollout bid_score checkpoint dataset}; do
  rm -rf corpus-min/$t && mkdir -p corpus-min/$t
  nice -n 15 target/x86_64-unknown-linux-gnu/release/$t -merge=1 -rss_limit_mb=2048 -timeout=5 \
    corpus-min/$t corpus/$t corpus-work/$t > logs/cmin-$t.log 2>&1
  rm -rf corpus/$t && mv corpus-min/$t corpus/$t
  echo "$t: $(ls corpus/$t | wc -l) inputs, $(du -sk corpus/$t | cut -f1) KiB"
done
