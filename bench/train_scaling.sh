#!/usr/bin/env bash
# Scaling of data-parallel training on this machine (docs/scale.md): trains CONFIG (default
# config/paper.json with train.batch_episodes = BATCH, default 10) for EPOCHS epochs (default 3)
# in one process, in 2 ranks on 127.0.0.1 (scripts/train-distributed) and, as root, in 2 ranks
# in two network namespaces joined by a veth pair (made here, deleted at exit), and prints per
# run the mean env-steps/s and all-reduce ms per update of the epochs after the first (rank 0's
# log). Needs build/tools/isac/isac and jq.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
isac="$here/build/tools/isac/isac"
config="${CONFIG:-$here/config/paper.json}"
batch="${BATCH:-10}"
epochs="${EPOCHS:-3}"
work="$(mktemp -d)"
ns="isacscale$$"
cleanup() {
  ip netns delete "${ns}1" 2> /dev/null || true
  ip netns delete "${ns}2" 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
jq ".train.batch_episodes = $batch | .train.episodes_per_epoch = $((batch * 5))" "$config" > "$work/config.json"
args=(--config "$work/config.json" --epochs "$epochs" --seed 1)
# Mean env_steps_per_s and allreduce_ms of the epochs after the first of a run folder's log.
summary() {
  jq -s -r --arg name "$1" '.[1:] | "\($name): \((map(.env_steps_per_s) | add / length) | floor) env-steps/s, " +
    "all-reduce \((map(.allreduce_ms) | add / length) * 1000 | round / 1000) ms per update " +
    "(waiting for the slower rank before it \((map(.allreduce_wait_ms) | add / length) * 10 | round / 10) ms), " +
    "\((map(.seconds / .updates) | add / length) * 1000 | round) ms per update in all"' "$2/log.jsonl"
}
echo "batch $batch episodes per update, $((batch * 5)) per epoch, $epochs epochs; load: $(cut -d' ' -f1-3 /proc/loadavg)"
"$isac" train "${args[@]}" --out "$work/one" > /dev/null
summary "1 process" "$work/one"
ISAC="$isac" "$here/scripts/train-distributed" 2 "${args[@]}" --out "$work/two" > /dev/null
summary "2 ranks, 127.0.0.1" "$work/two"
if [ "$(id -u)" -eq 0 ] && command -v ip > /dev/null; then
  ip netns add "${ns}1"
  ip netns add "${ns}2"
  ip link add "${ns}a" type veth peer name "${ns}b"
  ip link set "${ns}a" netns "${ns}1"
  ip link set "${ns}b" netns "${ns}2"
  ip -n "${ns}1" addr add 10.80.0.1/24 dev "${ns}a"
  ip -n "${ns}2" addr add 10.80.0.2/24 dev "${ns}b"
  for h in 1 2; do
    ip -n "$ns$h" link set lo up
  done
  ip -n "${ns}1" link set "${ns}a" up
  ip -n "${ns}2" link set "${ns}b" up
  ip netns exec "${ns}1" "$isac" train "${args[@]}" --out "$work/ns" --world-size 2 --rank 0 \
    --master 10.80.0.1:29500 > /dev/null &
  first=$!
  ip netns exec "${ns}2" "$isac" train "${args[@]}" --out "$work/ns" --world-size 2 --rank 1 \
    --master 10.80.0.1:29500 > /dev/null
  wait "$first"
  summary "2 ranks, two namespaces (veth)" "$work/ns"
else
  echo "2 ranks, two namespaces: skipped (needs root and ip)"
fi
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
