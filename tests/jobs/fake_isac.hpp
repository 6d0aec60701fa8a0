// A fake `isac` for the job tests: a small POSIX shell script, written by the test, that acts
// like `isac train` (writes log.csv, log.jsonl and a checkpoint holding the epoch, one epoch per
// `sleep_s`, honours SIGTERM and --resume) and `isac eval --json` (prints a JSON summary), with
// knobs for stalling, failing and the logged epoch time. It prints its arguments, its nice
// value and its CPUs to stderr, so a test sees how it was started.
#pragma once

#include <fstream>
#include <string>

#include <sys/stat.h>

namespace isac::jobs::testing {

// How the fake behaves.
struct FakeIsac {
  // Wall time per epoch (s) and the epoch time it logs ("seconds" of log.jsonl).
  double sleep_s = 0.02, epoch_s = 0.5;
  // A fresh run (not --resume) waits for a signal once it finished this many epochs (0 = never).
  int stall_after = 0;
  // Exits 3 at this epoch, before logging it (0 = never).
  int fail_at = 0;
};

// Writes the fake to `path` (executable) and returns the path.
inline std::string write_fake_isac(const std::string& path, const FakeIsac& f) {
  std::ofstream out(path);
  out << "#!/bin/sh\n"
      << "SLEEP_S=" << f.sleep_s << "\nEPOCH_S=" << f.epoch_s << "\nSTALL_AFTER=" << f.stall_after
      << "\nFAIL_AT=" << f.fail_at << "\n"
      << R"sh(cmd=$1; shift
echo "fake isac $cmd $*" >&2
awk '{print "nice " $19}' /proc/$$/stat >&2
grep Cpus_allowed_list /proc/$$/status >&2
trap 'echo "fake isac: terminated" >&2; exit 143' TERM
if [ "$cmd" = eval ]; then
  policy=; episodes=; seed=; config=
  while [ $# -gt 0 ]; do
    case $1 in --policy) policy=$2; shift;; --episodes) episodes=$2; shift;; --seed) seed=$2; shift;;
      --config) config=$2; shift;; esac
    shift
  done
  test -f "$config" || { echo "fake isac: $config: missing" >&2; exit 2; }
  case $policy in *bad.pt) echo "fake isac: $policy: not a checkpoint" >&2; exit 4;; esac
  printf '{"policy":"%s","episodes":%s,"seed":%s,"coverage_mean":0.5}\n' "$policy" "$episodes" "$seed"
  exit 0
fi
out=; epochs=; resume=; config=
while [ $# -gt 0 ]; do
  case $1 in --out) out=$2; shift;; --resume) resume=$2; out=$2; shift;; --epochs) epochs=$2; shift;;
    --config) config=$2; shift;; --seed) shift;; esac
  shift
done
if [ -n "$resume" ]; then
  e=$(cat "$out/checkpoint.pt")
  echo "fake isac: resumed from epoch $e" >&2
else
  test -f "$config" || { echo "fake isac: $config: missing" >&2; exit 2; }
  mkdir -p "$out"
  echo "epoch,coverage" > "$out/log.csv"
  : > "$out/log.jsonl"
  echo 0 > "$out/checkpoint.pt"
  e=0
fi
while [ "$e" -lt "$epochs" ]; do
  if [ "$STALL_AFTER" -gt 0 ] && [ "$e" -ge "$STALL_AFTER" ] && [ -z "$resume" ]; then
    sleep 600 & wait $!
  fi
  sleep "$SLEEP_S" & wait $!
  e=$((e + 1))
  if [ "$e" -eq "$FAIL_AT" ]; then echo "fake isac: boom at epoch $e" >&2; exit 3; fi
  echo "{\"epoch\":$e,\"coverage\":0.$e,\"discounted_reward\":-$e.5,\"efficiency\":0.25,\"seconds\":$EPOCH_S}" >> "$out/log.jsonl"
  echo "$e" > "$out/checkpoint.pt"
done
echo "fake isac: trained" >&2
)sh";
  out.close();
  ::chmod(path.c_str(), 0755);
  return path;
}

}  // namespace isac::jobs::testing
