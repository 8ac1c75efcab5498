#!/usr/bin/env bash
# Minimises each target's grown corpus (corpus-work/<target>, from run.sh) into corpus/<target>, kept
# small for the repository: libFuzzer's merge on edge coverage (-merge=1 -use_counters=0), then the
# seed-* inputs and the smallest merged inputs up to a byte budget per target ($BUDGET KiB, default 64;
# 96 for config and checkpoint, whose seeds are large).
set -eu
cd "$(dirname "$0")"
for t in ${TARGETS:-config store serve sim_rollout bid_score checkpoint dataset}; do
  budget=$(( ${BUDGET:-64} * 1024 ))
  case $t in config|checkpoint) budget=$(( ${BUDGET:-96} * 1024 ));; esac
  rm -rf corpus-min/$t && mkdir -p corpus-min/$t corpus-work/$t
  nice -n 15 target/x86_64-unknown-linux-gnu/release/$t -merge=1 -use_counters=0 -rss_limit_mb=2048 \
    -timeout=5 corpus-min/$t corpus/$t corpus-work/$t > logs/cmin-$t.log 2>&1
  mkdir -p corpus-min/$t.kept
  total=0
  for f in corpus/$t/seed-*; do
    [ -e "$f" ] || continue
    cp "$f" corpus-min/$t.kept/ && total=$(( total + $(stat -c %s "$f") ))
  done
  while read -r size f; do
    [ $(( total + size )) -gt $budget ] && break
    cp "$f" corpus-min/$t.kept/ && total=$(( total + size ))
  done < <(find corpus-min/$t -type f -printf '%s %p\n' | sort -n)
  rm -rf corpus/$t corpus-min/$t && mv corpus-min/$t.kept corpus/$t
  echo "$t: $(ls corpus/$t | wc -l) inputs, $total bytes"
done
