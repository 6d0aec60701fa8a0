"""isac_twin.client.Twin against a real `isac-twin --http` (loopback, a reserved DDS domain) with
a scripted isac-agent: status, state, scenario, control, episodes, the SSE stream, training jobs,
evaluations, checkpoints, policy, and errors carrying the problem+json fields. Every wait is
bounded."""

import fcntl
import json
import os
import random
import re
import subprocess
import time

import pytest

import isac_twin
from conftest import ISAC_AGENT, ISAC_TWIN, PAPER, SOURCE_DIR
from isac_twin.client import Twin, TwinError

TOKEN = "py-t0ken-for-the-test"


def reserve_domain():
    """A DDS domain in [1, 200] no other test process holds (the lock files of tests/support)."""
    for _ in range(4000):
        domain = random.randint(1, 200)
        fd = os.open(f"/tmp/isac-dds-domain-{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fd  # the lock lasts as long as fd stays open
        except OSError:
            os.close(fd)
    raise RuntimeError("no free DDS domain in [1, 200]")


def eventually(predicate, limit_s=90.0):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    return predicate()


@pytest.fixture(scope="module")
def twin(tmp_path_factory):
    if not (os.path.exists(ISAC_TWIN) and os.path.exists(ISAC_AGENT)):
        pytest.skip("isac-twin and isac-agent are built only with Fast DDS (ISAC_WITH_DDS)")
    tmp = tmp_path_factory.mktemp("twin")
    domain, lock = reserve_domain()
    (tmp / "token").write_text(TOKEN + "\n")
    agent = subprocess.Popen([ISAC_AGENT, "--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", str(domain)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    err_path = tmp / "twin.err"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(
            [ISAC_TWIN, "--config", PAPER, "--domain", str(domain), "--seed", "7", "--http", "127.0.0.1:0",
             "--paused", "--api-token-file", str(tmp / "token"), "--deadline-ms", "10000", "--join-timeout-ms",
             "60000", "--data", str(tmp / "data"), "--models", str(SOURCE_DIR / "models")],
            stdout=subprocess.DEVNULL, stderr=err, cwd=str(SOURCE_DIR))
    try:
        port = eventually(lambda: re.search(r"HTTP API on http://127\.0\.0\.1:([0-9]+)", err_path.read_text()))
        assert port, err_path.read_text()
        yield Twin(f"http://127.0.0.1:{port.group(1)}", token=TOKEN), proc, err_path
    finally:
        for p in (proc, agent):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        os.close(lock)


def test_status_state_control_and_stream(twin):
    client, _, _ = twin
    status = client.status()
    assert status["mode"] == "paused" and status["seed"] == 7 and status["num_uavs"] == 5
    client.step(3)
    assert eventually(lambda: client.status()["step"] == 3)
    state = client.state()
    assert state["step"] == 3 and state["episode"] == 0
    # The stream also sends `steps` events (every step's metrics, for the dashboard's chart).
    events = client.stream(limit=50, timeout_s=30)
    first = next(e for e in events if e["event"] == "state")
    assert first["event"] == "state" and first["data"]["step"] == 3 and int(first["id"]) > 0
    events.close()
    client.reset(seed=11)
    assert eventually(lambda: client.status()["episode"] == 1 and client.status()["seed"] == 11)
    client.pause()  # already paused: accepted
    with pytest.raises(TwinError) as refused:
        Twin(client.url).step(1)  # no token
    assert refused.value.status == 401


def test_scenario_get_and_put(twin):
    client, _, _ = twin
    scenario = client.scenario()
    assert scenario["config"]["uav"]["count"] == 5
    bad = json.loads(json.dumps(scenario["config"]))
    bad["episode"]["max_steps"] = 0
    with pytest.raises(TwinError) as refused:
        client.put_scenario(bad)
    e = refused.value
    assert e.status == 400 and e.field == "episode.max_steps" and e.allowed and e.title
    assert e.problem["status"] == 400 and "max_steps" in str(e)
    assert any(s["name"] == "paper" for s in client.scenarios()["scenarios"])


def test_episodes_as_rows(twin):
    client, _, _ = twin
    client.resume()
    assert eventually(lambda: len(client.episodes(dataframe=False)) >= 1, 120)
    client.pause()
    rows = client.episodes(dataframe=False)
    assert {"episode", "coverage", "discounted_reward", "seed"} <= set(rows[0])
    assert rows[0]["seed"] == 11
    # Episode 1 of run seed 11 is episode 1 of `isac eval --seed 11` (greedy agents).
    expected = isac_twin.evaluate("greedy", config=PAPER, episodes=2, seed=11)["per_episode"][1]
    assert rows[0]["episode"] == 1 and rows[0]["coverage"] == expected["coverage"]
    try:
        import pandas  # noqa: F401
    except ImportError:
        assert client.episodes() == client.episodes(dataframe=False)


def test_jobs_evaluations_checkpoints_and_policy(twin):
    client, _, _ = twin
    evaluation = client.evaluate("lawnmower", episodes=2, seed=4)
    done = eventually(lambda: client.evaluation(evaluation["id"])["state"] in ("finished", "failed"), 120)
    assert done
    result = client.evaluation(evaluation["id"])
    assert result["state"] == "finished", result
    assert result["result"] == isac_twin.evaluate("lawnmower", config=PAPER, episodes=2, seed=4)
    job = client.start_training(epochs=50, seed=3, config={"episode": {"max_steps": 5}})
    assert job["state"] in ("queued", "running")
    assert any(j["id"] == job["id"] for j in client.training_jobs())
    polled = client.training(job["id"])
    assert polled["epochs"] == 50 and "curve" in polled
    cancelled = client.cancel_training(job["id"])
    assert cancelled["state"] == "cancelled"
    with pytest.raises(TwinError) as again:
        client.cancel_training(job["id"])
    assert again.value.status == 409
    with pytest.raises(TwinError) as bad:
        client.start_training(epochs=0)
    assert bad.value.field == "epochs"
    checkpoints = client.checkpoints()
    assert any(c["id"] == "models/paper.pt" for c in checkpoints["checkpoints"])
    activation = client.set_policy("models/paper.pt")
    assert len(activation["sha256"]) == 64 and activation["run_id"] == client.status()["run_id"]
    with pytest.raises(TwinError) as outside:
        client.set_policy("../etc/passwd")
    assert outside.value.status == 400 and outside.value.field == "checkpoint"
    with pytest.raises(TwinError) as missing:
        client.training(999999)
    assert missing.value.status == 404


def test_stop_ends_the_twin(twin):
    client, proc, err_path = twin
    client.stop()
    assert proc.wait(timeout=60) == 0, err_path.read_text()
