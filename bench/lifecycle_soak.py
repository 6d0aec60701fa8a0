#!/usr/bin/python3
"""lifecycle_soak: an operator's week on one twin and its agents, in cycles (issue 23 section 2).

One isac-twin --http on a reserved DDS domain and one greedy isac-agent per UAV for the whole
soak. A cycle: 1. SIGKILL of the twin, restart on the same --data; 2. a stop command (exit 0),
restart; 3. a scenario PUT with the other UAV count M; 4. pause, step, resume; 5. SIGKILL of
one agent, restart; 6. SIGSTOP of one agent, SIGCONT. Checks: every run's first episode has
missed_actions 0; no agent dies but by the soak's SIGKILL; the episodes around a pause miss
nothing; every finished episode equals `isac eval --policy greedy` of its run's seed and config
(but those in which an agent was killed or stopped). docs/twin.md "Lifecycle soak".
"""
import argparse
import atexit
import ctypes
import fcntl
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

# The repository root (this file is bench/lifecycle_soak.py).
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Children still to end at exit: (Popen, whether it leads a process group of its own to end).
CHILDREN = []
# Summary counts that must be 0 for the soak to pass.
MUST_BE_ZERO = ("runs_unserved", "agent_crashes", "agent_bad_exits", "missed_steps_after_pauses",
                "episodes_differing", "unexpected_missed_actions", "failures")


class SoakFailure(Exception):
    """A bounded wait that ran out or a process that broke its contract: ends the soak."""


def child_setup():
    """In a child before exec: SIGKILL it when the soak dies (Linux PR_SET_PDEATHSIG)."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)


def spawn(argv, log_path, cwd, group=False):
    """Starts argv with stdout and stderr in log_path; registers it for the exit cleanup."""
    with open(log_path, "ab") as log:
        p = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, cwd=cwd,
                             preexec_fn=child_setup, start_new_session=True)
    CHILDREN.append((p, group))
    return p


def end_children():
    """Exit cleanup: every child still running is killed (a stress-ng by its process group)."""
    for p, group in CHILDREN:
        kill = os.killpg if group else os.kill
        for sig, wait_s in ((signal.SIGTERM, 5), (signal.SIGKILL, 10)):
            if p.poll() is None and (group or sig == signal.SIGKILL):
                try:
                    kill(p.pid, sig)
                    p.wait(wait_s)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    pass


def on_signal(number, _frame):
    """SIGINT/SIGTERM/SIGHUP: leave through SystemExit, so atexit ends the children."""
    raise SystemExit(128 + number)


def tail(path, lines=25):
    """The last lines of a log file, indented, for failure reports."""
    try:
        with open(path, errors="replace") as f:
            return "\n".join("    | " + t for t in f.read().splitlines()[-lines:])
    except OSError as e:
        return "    (cannot read: %s)" % e


def reserve_domain(rng):
    """A DDS domain id in [1, 200] that nobody else holds (kept locked until this process exits)."""
    for _ in range(4000):
        domain = rng.randint(1, 200)
        fd = os.open("/tmp/isac-dds-domain-%d.lock" % domain, os.O_CREAT | os.O_RDWR | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fd
        except OSError:
            os.close(fd)
    sys.exit("lifecycle_soak: no free DDS domain in [1, 200]: every /tmp/isac-dds-domain-*.lock is held")


def http(base, method, path, body=None, timeout_s=10.0):
    """One request to the twin's API: (status, parsed JSON or text); status 0 if unreachable."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as r:
            status, raw = r.status, r.read()
    except urllib.error.HTTPError as e:
        status, raw = e.code, e.read()
    except (urllib.error.URLError, OSError):
        return 0, None
    try:
        return status, json.loads(raw)
    except ValueError:
        return status, raw.decode(errors="replace")


def wait_for(what, predicate, timeout_s, poll_s=0.1):
    """Polls predicate until it returns something truthy (returned); SoakFailure after timeout_s."""
    until = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > until:
            raise SoakFailure("%s: not within %g s" % (what, timeout_s))
        time.sleep(poll_s)


class Soak:
    """The twin, the agents, the runs seen and the counts of one soak."""

    def __init__(self, args):
        self.a = args
        self.rng = random.Random(args.seed)
        self.work = tempfile.mkdtemp(prefix="isac-lifecycle-soak-")
        self.logs = os.path.join(self.work, "logs")
        os.makedirs(self.logs)
        self.data = os.path.join(self.work, "data")
        self.domain, self._lock_fd = reserve_domain(self.rng)
        self.uav_counts = args.uav_counts
        self.configs = {m: self.write_config(m) for m in self.uav_counts}
        self.m = self.uav_counts[0]
        self.twin, self.base, self.twin_log, self.starts = None, None, None, 0
        self.agents, self.agent_logs, self.agent_starts = {}, {}, {}
        # Per run id: seed, config file, excluded episode ranges, episodes fetched, compared up to.
        self.runs, self.evals = {}, {}
        self.counts = {k: 0 for k in ("runs", "runs_unserved", "agent_crashes", "agent_bad_exits",
                                      "missed_steps_after_pauses", "episodes_compared", "episodes_differing",
                                      "episodes_excluded", "unexpected_missed_actions", "failures",
                                      "twin_sigkills", "twin_stops", "scenario_puts", "pauses",
                                      "agent_sigkills", "agent_sigstops", "participant_reopens")}
        self.compared_keys, self.failure_notes, self.cycles_done = set(), [], 0
        # Seconds from an agent's restart (or SIGCONT) to its UAV's next answer.
        self.rejoin_s = []
        self.events = open(os.path.join(self.logs, "soak.log"), "a")

    def note(self, text):
        """An event line in soak.log (and on stderr with --verbose)."""
        line = "%s %s" % (time.strftime("%H:%M:%S"), text)
        if self.a.verbose:
            print(line, file=self.events, flush=True)
        print(line, file=sys.stderr if self.a.verbose else self.events, flush=True)

    def problem(self, count, text, logs=(), amount=1):
        """Counts a broken check (by amount), notes it and prints the tails of the relevant logs."""
        self.counts[count] += amount
        self.failure_notes.append(text)
        self.note("FAILED: " + text)
        print("lifecycle_soak: FAILED: " + text, file=sys.stderr)
        for path in logs:
            print("  %s:\n%s" % (path, tail(path)), file=sys.stderr)

    def write_config(self, m):
        """A config derived from the base config with M UAVs and short episodes; returns its path."""
        with open(self.a.config) as f:
            doc = json.load(f)
        doc["uav"]["count"], doc["episode"]["max_steps"] = m, self.a.steps
        path = os.path.join(self.work, "config-m%d.json" % m)
        with open(path, "w") as f:
            json.dump(doc, f, indent=1)
        return path

    def start_agent(self, uav):
        """Starts (or restarts) the greedy agent of UAV `uav`, one process for life."""
        n = self.agent_starts.get(uav, 0) + 1
        self.agent_starts[uav] = n
        log = os.path.join(self.logs, "agent-%d.%d.log" % (uav, n))
        self.agent_logs[uav] = log
        self.agents[uav] = spawn([self.a.agent, "--policy", "greedy", "--uav", str(uav), "--domain",
                                  str(self.domain)], log, self.work)
        self.note("agent %d started (pid %d, log %s)" % (uav, self.agents[uav].pid, log))

    def check_agents(self):
        """Counts and restarts every agent that exited though nobody meant it to."""
        for uav, p in sorted(self.agents.items()):
            rc = p.poll()
            if rc is None:
                continue
            how = "killed by signal %d" % -rc if rc < 0 else "exited with status %d" % rc
            self.problem("agent_crashes", "agent of UAV %d (pid %d) %s" % (uav, p.pid, how), [self.agent_logs[uav]])
            self.start_agent(uav)

    def start_twin(self, seed):
        """Starts isac-twin on the data folder with the current M; waits for its API and run id."""
        self.starts += 1
        self.twin_log = os.path.join(self.logs, "twin-%d.log" % self.starts)
        argv = [self.a.twin, "--http", "127.0.0.1:0", "--data", self.data, "--domain", str(self.domain),
                "--config", self.configs[self.m], "--seed", str(seed), "--deadline-ms", str(self.a.deadline_ms)]
        self.twin = spawn(argv, self.twin_log, self.work)
        self.note("twin started: %s (pid %d)" % (" ".join(argv[1:]), self.twin.pid))

        def api_url():
            self.twin_alive()
            with open(self.twin_log, errors="replace") as f:
                found = re.search(r"HTTP API on (http://[0-9.]+:[0-9]+)", f.read())
            return found.group(1) if found else None

        self.base = wait_for("twin %d: HTTP API line" % self.starts, api_url, self.a.timeout_s)
        return self.wait_new_run(None)

    def twin_alive(self):
        """SoakFailure when the twin exited though the soak did not end it."""
        if self.twin.poll() is not None:
            raise SoakFailure("twin (pid %d) exited with status %s" % (self.twin.pid, self.twin.returncode))

    def status(self):
        """GET /api/v1/status (None while it does not answer)."""
        self.twin_alive()
        code, body = http(self.base, "GET", "/api/v1/status")
        return body if code == 200 and isinstance(body, dict) else None

    def control(self, command, **fields):
        """POST /api/v1/control; SoakFailure unless 202."""
        code, body = http(self.base, "POST", "/api/v1/control", dict(command=command, **fields))
        if code != 202:
            raise SoakFailure("control %s answered %s: %s" % (command, code, body))

    def metrics(self):
        """GET /api/v1/metrics: the run's steps and counters."""
        code, body = http(self.base, "GET", "/api/v1/metrics")
        if code != 200:
            raise SoakFailure("GET /api/v1/metrics answered %s" % code)
        return body

    def status_when(self, what, predicate, poll_s=0.05):
        """Waits until the twin's status satisfies predicate; returns that status."""
        def check():
            s = self.status()
            return s if s and predicate(s) else None

        return wait_for(what, check, self.a.timeout_s, poll_s)

    def wait_new_run(self, old_run):
        """Waits for a run id other than old_run, records the run, checks its first episode."""
        def new_run():
            s = self.status()
            return s if s and s.get("run_id") and s["run_id"] != old_run else None

        st = wait_for("a new run (after run %s)" % old_run, new_run, self.a.timeout_s)
        run = st["run_id"]
        if st["num_uavs"] != self.m:
            raise SoakFailure("run %d has %d UAVs, the soak expected %d" % (run, st["num_uavs"], self.m))
        self.runs[run] = {"seed": st["seed"], "excluded": [], "episodes": [], "compared": -1, "config": None}
        self.counts["runs"] += 1
        first = self.wait_episode(run, 0)
        self.note("run %d (seed %d, M %d): episode 0 missed_actions %d" % (run, st["seed"], self.m,
                                                                        first["missed_actions"]))
        if first["missed_actions"] != 0:
            self.problem("runs_unserved", "run %d not served from its first step: episode 0 missed %d UAV-steps"
                         % (run, first["missed_actions"]), [self.twin_log] + list(self.agent_logs.values()))
        return run

    def fetch_episodes(self, run):
        """Appends the run's episodes the store has finished since the last call; returns them all."""
        known = self.runs[run]["episodes"]
        while True:
            code, body = http(self.base, "GET", "/api/v1/episodes?run=%d&limit=10000&offset=%d" % (run, len(known)),
                              timeout_s=30)
            if code != 200:
                raise SoakFailure("GET /api/v1/episodes?run=%d answered %s: %s" % (run, code, body))
            known.extend(body["episodes"])
            if not body["episodes"] or len(known) >= body["total"]:
                return known

    def wait_episode(self, run, index):
        """Waits until episode `index` of `run` is finished; returns it."""
        def finished():
            self.check_agents()
            done = [e for e in self.fetch_episodes(run) if e["episode"] >= index]
            return min(done, key=lambda e: e["episode"]) if done else None

        # Without agents an episode lasts max_steps deadlines: allow that on top of the timeout.
        limit_s = self.a.timeout_s + self.a.steps * self.a.deadline_ms / 1000.0
        return wait_for("run %d: episode %d finished" % (run, index), finished, limit_s, 0.2)

    def run_config(self, run):
        """The run's config (GET /api/v1/runs) written to a file for isac eval; its path."""
        if self.runs[run]["config"] is None:
            code, body = http(self.base, "GET", "/api/v1/runs", timeout_s=30)
            record = next((r for r in body["runs"] if r["run_id"] == run), None) if code == 200 else None
            if record is None:
                raise SoakFailure("run %d is not in GET /api/v1/runs (%s)" % (run, code))
            path = os.path.join(self.work, "run-%d.json" % run)
            with open(path, "w") as f:
                json.dump(record["config"], f)
            self.runs[run]["config"] = path
        return self.runs[run]["config"]

    def eval_episodes(self, run, count):
        """isac eval --policy greedy of the run's seed and config: its per_episode list (>= count)."""
        have = self.evals.get(run, [])
        if len(have) >= count:
            return have
        count = max(count, 2 * len(have))
        argv = [self.a.isac, "eval", "--policy", "greedy", "--episodes", str(count), "--seed",
                str(self.runs[run]["seed"]), "--config", self.run_config(run), "--json"]
        done = subprocess.run(argv, capture_output=True, timeout=600, cwd=self.work)
        if done.returncode != 0:
            raise SoakFailure("%s exited %d: %s" % (" ".join(argv), done.returncode, done.stderr.decode()[-2000:]))
        self.evals[run] = json.loads(done.stdout)["per_episode"]
        return self.evals[run]

    def compare_runs(self):
        """Compares every run's episodes finished since the last call with isac eval, key for key."""
        for run, r in self.runs.items():
            episodes = [e for e in self.fetch_episodes(run) if e["episode"] > r["compared"]]
            if not episodes:
                continue
            ref = self.eval_episodes(run, max(e["episode"] for e in episodes) + 1)
            for e in episodes:
                i = e["episode"]
                r["compared"] = max(r["compared"], i)
                if any(lo <= i <= hi for lo, hi in r["excluded"]):
                    self.counts["episodes_excluded"] += 1
                    continue
                keys = sorted(set(e) & set(ref[i]))
                if len(keys) < 4:
                    raise SoakFailure("the twin's episodes and isac eval's share only the keys %s" % keys)
                self.compared_keys.update(keys)
                self.counts["episodes_compared"] += 1
                self.counts["unexpected_missed_actions"] += e["missed_actions"]
                differing = [k for k in keys if e[k] != ref[i][k]] + (["seed"] if e["seed"] != r["seed"] else [])
                if differing:
                    self.problem("episodes_differing", "run %d episode %d differs from isac eval in %s: %s against %s"
                                 % (run, i, differing, {k: e[k] for k in differing},
                                    {k: ref[i].get(k, r["seed"]) for k in differing}), [self.twin_log])

    def running_run(self, min_step=2):
        """Waits until the twin is running a step >= min_step of some episode; its status."""
        return self.status_when("twin running (step >= %d)" % min_step,
                                lambda s: s["mode"] == "running" and s["step"] >= min_step, 0.02)

    def kill_twin(self):
        """1. SIGKILL of the twin mid-episode, a restart on the same --data."""
        st = self.running_run()
        self.twin.send_signal(signal.SIGKILL)
        rc = self.twin.wait(30)
        self.counts["twin_sigkills"] += 1
        self.note("twin SIGKILLed in run %d episode %d step %d (status %d)" % (st["run_id"], st["episode"],
                                                                             st["step"], rc))
        if rc != -signal.SIGKILL:
            raise SoakFailure("SIGKILLed twin ended with status %d" % rc)
        self.start_twin(self.rng.randrange(1, 1 << 31))

    def stop_twin(self, restart=True):
        """2. A stop command: the twin exits 0 (then a restart)."""
        st = self.running_run() if restart else self.status()
        self.control("stop")
        rc = self.twin.wait(self.a.timeout_s)  # TimeoutExpired ends the soak as a failure
        self.counts["twin_stops"] += 1
        self.note("twin stopped in run %d episode %d: exit %d" % (st["run_id"], st["episode"], rc))
        if rc != 0:
            raise SoakFailure("stopped twin exited with status %d" % rc)
        if restart:
            self.start_twin(self.rng.randrange(1, 1 << 31))

    def put_scenario(self):
        """3. A scenario PUT with the other M; the twin starts a new run after the episode."""
        st = self.running_run()
        self.m = self.uav_counts[(self.uav_counts.index(self.m) + 1) % len(self.uav_counts)]
        with open(self.configs[self.m]) as f:
            code, body = http(self.base, "PUT", "/api/v1/scenario", json.load(f))
        if code != 202:
            raise SoakFailure("PUT /api/v1/scenario answered %s: %s" % (code, body))
        self.counts["scenario_puts"] += 1
        self.note("scenario with M %d put in run %d episode %d" % (self.m, st["run_id"], st["episode"]))
        self.wait_new_run(st["run_id"])

    def pause_step_resume(self):
        """4. A pause, step (1-3 steps), resume; the episodes around them must miss nothing."""
        st = self.running_run()
        run = st["run_id"]
        self.control("pause")
        wait_for("mode paused", lambda: (self.status() or {}).get("mode") == "paused", self.a.timeout_s)
        time.sleep(self.a.deadline_ms / 1000.0 + 0.2)  # the step that was open ends
        m0, at, pause_s, n = self.metrics(), self.status(), self.rng.uniform(*self.a.pause_s), self.rng.randint(1, 3)
        time.sleep(pause_s)
        if self.metrics()["steps"] != m0["steps"]:
            raise SoakFailure("run %d stepped while paused (%d -> %d)" % (run, m0["steps"], self.metrics()["steps"]))
        self.control("step", steps=n)
        wait_for("%d step(s) taken while paused" % n, lambda: self.metrics()["steps"] >= m0["steps"] + n,
                 self.a.timeout_s)
        time.sleep(0.5)
        m1, last = self.metrics(), self.status()
        if m1["steps"] != m0["steps"] + n or last["mode"] != "paused":
            raise SoakFailure("step %d while paused took %d steps, mode %s" % (n, m1["steps"] - m0["steps"],
                                                                               last["mode"]))
        self.control("resume")
        self.counts["pauses"] += 1
        self.note("run %d paused %.1f s at episode %d step %d, then %d step(s) to episode %d step %d, resumed"
                  % (run, pause_s, at["episode"], at["step"], n, last["episode"], last["step"]))
        self.wait_episode(run, last["episode"])
        missed = sum(e["missed_actions"] for e in self.fetch_episodes(run)
                     if at["episode"] <= e["episode"] <= last["episode"])
        if missed:
            in_steps = m1["counters"]["missed_actions"] - m0["counters"]["missed_actions"]
            self.problem("missed_steps_after_pauses", "run %d: episodes %d-%d around the pause missed %d UAV-steps "
                         "(%d of them in the %d step(s) commanded)" % (run, at["episode"], last["episode"], missed,
                                                                       in_steps, n),
                         [self.twin_log] + list(self.agent_logs.values()), amount=missed)
        return pause_s

    def exclude_and_settle(self, run, first, missed_before, t0, what, uav):
        """Waits until the twin missed steps (the agent was gone) and UAV `uav` answered again; excludes
        episodes first..(that one) of run from the comparison; waits for a clean episode after."""
        wait_for("%s: the twin missing steps" % what,
                 lambda: self.metrics()["counters"]["missed_actions"] > missed_before, self.a.timeout_s)
        back = self.status_when("%s: UAV %d answered again" % (what, uav),
                                lambda s: s["mode"] == "running" and uav in s["matched_uavs"])
        self.rejoin_s.append(time.monotonic() - t0)
        if back["run_id"] != run:
            raise SoakFailure("%s: run changed from %d to %d" % (what, run, back["run_id"]))
        self.runs[run]["excluded"].append((first, back["episode"]))
        self.note("%s: UAV %d served again in episode %d; episodes %d-%d excluded" % (what, uav, back["episode"],
                                                                                  first, back["episode"]))
        self.wait_episode(run, back["episode"] + 1)

    def kill_agent(self):
        """5. SIGKILL of one agent and its restart."""
        uav, st = self.rng.choice(range(self.m)), self.running_run()
        missed, p = self.metrics()["counters"]["missed_actions"], self.agents[uav]
        p.send_signal(signal.SIGKILL)
        rc = p.wait(30)
        self.counts["agent_sigkills"] += 1
        self.note("agent %d SIGKILLed in run %d episode %d (status %d)" % (uav, st["run_id"], st["episode"], rc))
        if rc != -signal.SIGKILL:
            self.problem("agent_crashes", "agent %d ended with status %d before its SIGKILL" % (uav, rc),
                         [self.agent_logs[uav]])
        t0 = time.monotonic()
        self.start_agent(uav)
        self.exclude_and_settle(st["run_id"], st["episode"], missed, t0, "agent %d restart" % uav, uav)
        return uav

    def stop_agent(self):
        """6. SIGSTOP of one agent for --stop-s, then SIGCONT."""
        uav, st = self.rng.choice(range(self.m)), self.running_run()
        missed, p = self.metrics()["counters"]["missed_actions"], self.agents[uav]
        p.send_signal(signal.SIGSTOP)
        self.counts["agent_sigstops"] += 1
        time.sleep(self.a.stop_s)
        if p.poll() is not None:
            self.problem("agent_crashes", "agent %d died in SIGSTOP (%d)" % (uav, p.returncode), [self.agent_logs[uav]])
        p.send_signal(signal.SIGCONT)
        t0 = time.monotonic()
        self.note("agent %d SIGSTOPped %.1f s in run %d episode %d, then SIGCONT" % (uav, self.a.stop_s,
                                                                                    st["run_id"], st["episode"]))
        self.exclude_and_settle(st["run_id"], st["episode"], missed, t0, "agent %d SIGCONT" % uav, uav)
        return uav

    def cycle(self, number):
        """One cycle: the six operations in order, then the checks over every run."""
        t0, before = time.monotonic(), dict(self.counts)
        self.kill_twin(), self.stop_twin(), self.put_scenario()
        pause_s, killed, stopped = self.pause_step_resume(), self.kill_agent(), self.stop_agent()
        self.check_agents()
        self.compare_runs()
        self.cycles_done = number + 1
        d = {k: self.counts[k] - before[k] for k in self.counts}
        print("cycle %d/%d: M now %d, runs %d (unserved %d), agent crashes %d, pause %.1f s (missed after it %d), "
              "agent %d killed, agent %d stopped, episodes compared %d (differing %d, excluded %d), %.1f s"
              % (number + 1, self.a.cycles, self.m, d["runs"], d["runs_unserved"], d["agent_crashes"], pause_s,
                 d["missed_steps_after_pauses"], killed, stopped, d["episodes_compared"], d["episodes_differing"],
                 d["episodes_excluded"], time.monotonic() - t0), flush=True)

    def start(self):
        """Stress (with --stress), the agents, then the first twin."""
        if self.a.stress:
            spawn(["stress-ng", "--cpu", "2", "--timeout", "%ds" % (self.a.cycles * 600 + 600)],
                  os.path.join(self.logs, "stress-ng.log"), self.work, group=True)
        for uav in range(max(self.uav_counts)):
            self.start_agent(uav)
        self.start_twin(self.rng.randrange(1, 1 << 31))

    def finish(self):
        """Pauses the last run, compares it, stops the twin, then ends each agent with SIGINT (exit 0)."""
        if self.twin and self.twin.poll() is None:
            self.control("pause")
            time.sleep(self.a.deadline_ms / 1000.0 + 0.5)
            self.compare_runs()
            self.stop_twin(restart=False)
        self.check_agents()
        for uav, p in sorted(self.agents.items()):
            p.send_signal(signal.SIGINT)
        for uav, p in sorted(self.agents.items()):
            try:
                rc = p.wait(30)
            except subprocess.TimeoutExpired:
                rc = "no exit within 30 s of SIGINT"
            if rc != 0:
                self.problem("agent_bad_exits", "agent %d: %s after SIGINT" % (uav, rc), [self.agent_logs[uav]])

    def count_reopens(self):
        """Agent log lines that say a participant is reopened (the design of issue 23 has none)."""
        for name in sorted(os.listdir(self.logs)):
            if name.startswith("agent-"):
                with open(os.path.join(self.logs, name), errors="replace") as f:
                    self.counts["participant_reopens"] += len(re.findall(r"(?im)^.*\breopening\b", f.read()))

    def summary(self, wall_s):
        """The JSON summary of the soak."""
        self.count_reopens()
        s = {"cycles": self.cycles_done, "cycles_asked": self.a.cycles}
        s.update(self.counts)
        s.update({"wall_s": round(wall_s, 1), "stress": self.a.stress, "seed": self.a.seed,
                  "pause_s": self.a.pause_s, "uav_counts": self.uav_counts, "max_steps": self.a.steps,
                  "deadline_ms": self.a.deadline_ms, "domain": self.domain, "compared_keys": sorted(self.compared_keys),
                  "agent_rejoin_s_max": round(max(self.rejoin_s), 2) if self.rejoin_s else None,
                  "failure_notes": self.failure_notes[:20], "logs": self.logs,
                  "passed": all(self.counts[k] == 0 for k in MUST_BE_ZERO)})
        return s


def parse_args(argv):
    """The command line."""
    build = os.path.join(ROOT, "build")
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cycles", type=int, default=30, help="cycles to run (default 30)")
    p.add_argument("--pause-s", default="10,30", help="LOW,HIGH: pause length range in s (default 10,30)")
    p.add_argument("--stop-s", type=float, default=5.0, help="SIGSTOP length of an agent in s (default 5)")
    p.add_argument("--stress", action="store_true", help="run stress-ng --cpu 2 for the soak's length")
    p.add_argument("--seed", type=int, default=1, help="seed of the soak's choices and the twins' seeds")
    p.add_argument("--keep", action="store_true", help="keep the logs folder also when the soak passes")
    p.add_argument("--json", help="also write the JSON summary to this file")
    p.add_argument("--verbose", action="store_true", help="print every event to stderr")
    p.add_argument("--uav-counts", default="5,6", help="the UAV counts M the scenario PUTs alternate (default 5,6)")
    p.add_argument("--steps", type=int, default=40, help="episode.max_steps of the soak's configs (default 40)")
    p.add_argument("--deadline-ms", type=int, default=500, help="isac-twin --deadline-ms (default 500)")
    p.add_argument("--timeout-s", type=float, default=60.0, help="bound of every wait (default 60)")
    p.add_argument("--config", default=os.path.join(ROOT, "config", "paper.json"), help="base config")
    for flag, path in (("twin", "services/twin/isac-twin"), ("agent", "agents/uav/isac-agent"),
                       ("isac", "tools/isac/isac")):
        p.add_argument("--" + flag, default=os.path.join(build, path), help="default: %s/%s" % (build, path))
    a = p.parse_args(argv)
    try:
        a.pause_s = [float(x) for x in a.pause_s.split(",")]
        a.uav_counts = [int(x) for x in a.uav_counts.split(",")]
    except ValueError:
        p.error("--pause-s and --uav-counts take numbers separated by a comma")
    if len(a.pause_s) != 2 or not 0 <= a.pause_s[0] <= a.pause_s[1]:
        p.error("--pause-s = %s: expected LOW,HIGH with 0 <= LOW <= HIGH" % a.pause_s)
    if len(a.uav_counts) < 2 or min(a.uav_counts) < 1 or a.cycles < 1 or a.steps < 5:
        p.error("expected --cycles >= 1, --steps >= 5 and at least two --uav-counts >= 1")
    a.twin, a.agent, a.isac, a.config = (os.path.abspath(x) for x in (a.twin, a.agent, a.isac, a.config))
    for exe in (a.twin, a.agent, a.isac):
        if not os.access(exe, os.X_OK):
            p.error("%s is not an executable (build first, or pass --twin/--agent/--isac)" % exe)
    return a


def main(argv):
    """Runs the soak; prints the per-cycle lines and the JSON summary; 0 when it passed."""
    args = parse_args(argv)
    atexit.register(end_children)
    for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, on_signal)
    t0 = time.monotonic()
    soak = Soak(args)
    print("lifecycle_soak: %d cycle(s) on DDS domain %d, logs in %s" % (args.cycles, soak.domain, soak.logs),
          flush=True)
    try:
        soak.start()
        for number in range(args.cycles):
            soak.cycle(number)
        soak.finish()
    except (SoakFailure, subprocess.TimeoutExpired) as e:
        logs = [soak.twin_log] + list(soak.agent_logs.values()) if soak.twin_log else []
        soak.problem("failures", str(e), logs)
    end_children()
    summary = soak.summary(time.monotonic() - t0)
    summary["logs_kept"] = args.keep or not summary["passed"]
    text = json.dumps(summary, indent=1)
    print(text, flush=True)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    if not summary["logs_kept"]:
        shutil.rmtree(soak.work, ignore_errors=True)
    return 0 if summary["passed"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
