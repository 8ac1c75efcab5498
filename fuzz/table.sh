#!/usr/bin/env bash
# Prints the run table of docs/security.md from the logs of `run.sh` (fuzz/logs/<target>.log): the last
# progress line of each target (executions, edges, features, OOM / timeout / crash) and its seconds.
cd "$(dirname "$0")"
echo "| Target | Seconds | Executions | Edges (\`cov\`) | Features (\`ft\`) | OOM / timeout / crash |"
echo "|---|---|---|---|---|---|"
for t in ${TARGETS:-config store serve sim_rollout bid_score checkpoint dataset}; do
  [ -f logs/$t.log ] || continue
  last=$(grep -E '^#[0-9]+: cov:' logs/$t.log | tail -1)
  execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
  cov=$(sed -E 's/.* cov: ([0-9]+).*/\1/' <<<"$last")
  ft=$(sed -E 's/.* ft: ([0-9]+).*/\1/' <<<"$last")
  bad=$(sed -E 's/.*oom\/timeout\/crash: ([0-9\/]+).*/\1/' <<<"$last" | sed 's/\// \/ /g')
  secs=$(grep -oE 'exiting: [0-9]+ time: [0-9]+s' logs/$t.log | sed -E 's/.*time: ([0-9]+)s/\1/')
  printf '| `%s` | %s | %s | %s | %s | %s |\n' "$t" "${secs:-running}" "$execs" "$cov" "$ft" "$bad"
done
