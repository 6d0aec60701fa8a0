#!/bin/bash
# restart_soak: kills twins and agents at random moments over and over and reports how many
# restarts were not served. Not a test (it takes minutes and measures robustness, not a fixed
# property); run it after touching the DDS glue:
#   bench/restart_soak.sh [twin|agent] [ROUNDS] [DOMAIN]
#   twin:  one agent outlives ROUNDS twins, each SIGKILLed while stepping flat out; after each,
#          a fresh twin plays one 50-step episode: "missed_actions" must be 0 (the doomed twins
#          skip the one-twin-per-domain check, --discovery-ms 0, so they step before the kill).
#   agent: one twin runs; an agent serving UAVs 3,4 is started, stopped after 2 s (it must have
#          answered steps), and a second one is SIGKILLed at a random moment, ROUNDS times.
# BUILD (default build/) holds the binaries; FASTRTPS_DEFAULT_PROFILES_FILE is honoured.
set -u
mode=${1:-twin}; rounds=${2:-15}; domain=${3:-$((100 + RANDOM % 100))}
# Hold the domain's lock, as the tests do (services/process/spawn.hpp), so a test run
# beside this soak never shares its domain.
exec 9> "/tmp/isac-dds-domain-$domain.lock"
flock -n 9 || { echo "restart_soak: domain $domain is held by another process (a test?)" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD:-$root/build}
twin=$build/services/twin/isac-twin; agent=$build/agents/uav/isac-agent
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cfg=$work/cfg.json
sed -e 's/"max_steps": *[0-9]*/"max_steps": 50/' "$root/config/paper.json" > "$cfg"
fails=0
if [ "$mode" = twin ]; then
  "$agent" --policy greedy --uav 0,1,2,3,4 --domain "$domain" 2> "$work/agent.err" &
  ag=$!
  sleep 1
  for i in $(seq 1 "$rounds"); do
    "$twin" --config "$cfg" --domain "$domain" --episodes 1000 --seed 5 --discovery-ms 0 > /dev/null 2>&1 &
    doomed=$!
    sleep 0.$((RANDOM % 9 + 1))
    kill -9 $doomed; wait $doomed 2> /dev/null
    timeout 60 "$twin" --config "$cfg" --domain "$domain" --episodes 1 --seed 9 --deadline-ms 2000 \
      --join-timeout-ms 5000 > /dev/null 2> "$work/twin.err"
    missed=$(grep -o '"missed_actions":[0-9]*' "$work/twin.err" | cut -d: -f2)
    echo "round $i: missed actions ${missed:-none (twin did not finish)}"
    [ "${missed:-x}" = 0 ] || fails=$((fails + 1))
  done
  kill -INT $ag; wait $ag
  tail -1 "$work/agent.err"
else
  "$twin" --config "$cfg" --domain "$domain" --deadline-ms 200 > /dev/null 2> "$work/twin.err" &
  tw=$!
  "$agent" --policy greedy --uav 0,1,2 --domain "$domain" 2> /dev/null &
  a=$!
  for i in $(seq 1 "$rounds"); do
    "$agent" --policy greedy --uav 3,4 --domain "$domain" 2> "$work/b.err" &
    b=$!
    sleep 2
    kill -INT $b; wait $b
    answered=$(grep -o 'answered [0-9]* steps' "$work/b.err" | cut -d' ' -f2)
    echo "round $i: restarted agent answered ${answered:-?} steps in 2 s"
    [ "${answered:-0}" -gt 0 ] || fails=$((fails + 1))
    "$agent" --policy greedy --uav 3,4 --domain "$domain" 2> /dev/null &
    b=$!
    sleep 0.$((RANDOM % 9 + 1))
    kill -9 $b; wait $b 2> /dev/null
  done
  [ -n "${SOAK_PS:-}" ] && pgrep -a isac-agent
  kill -INT $tw $a; wait $tw $a
fi
echo "restart_soak $mode: $fails of $rounds restarts not served"
