"""A small client of the twin's HTTP API (docs/api.md) on the standard library (urllib).

    from isac_twin.client import Twin
    twin = Twin("http://127.0.0.1:8080", token=None)
    twin.status()                        # run_id, seed, mode, episode, step, ...
    twin.control("step", steps=3)
    for event in twin.stream(limit=10):  # server-sent events as dicts
        print(event["event"], event["data"]["step"])

Every body is sent as JSON with Content-Type: application/json; a token is sent as
`Authorization: Bearer <token>`. An answer other than 2xx raises TwinError, which carries the
problem+json fields (type, title, status, detail, field, allowed).
"""

import json
import urllib.error
import urllib.parse
import urllib.request


class TwinError(Exception):
    """An error answer of the API: its RFC 9457 problem fields as attributes."""

    def __init__(self, status, problem):
        self.status = status
        self.problem = dict(problem)
        self.type = problem.get("type")
        self.title = problem.get("title")
        self.detail = problem.get("detail")
        self.field = problem.get("field")
        self.allowed = problem.get("allowed")
        text = f"{status} {self.title or ''}".strip()
        if self.detail:
            text += f": {self.detail}"
        super().__init__(text)


class Twin:
    """A twin's API at `url` (e.g. "http://127.0.0.1:8080"), with an optional bearer token."""

    def __init__(self, url, token=None, timeout_s=30.0):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout_s = timeout_s

    # --- plumbing -------------------------------------------------------------------------
    def _request(self, method, path, body=None, query=None, headers=None):
        target = self.url + path
        if query:
            target += "?" + urllib.parse.urlencode({k: v for k, v in query.items() if v is not None})
        data = None
        all_headers = {"Accept": "application/json"}
        if body is not None:
            data = json.dumps(body).encode("utf-8")
            all_headers["Content-Type"] = "application/json"
        if self.token is not None:
            all_headers["Authorization"] = f"Bearer {self.token}"
        all_headers.update(headers or {})
        return urllib.request.Request(target, data=data, method=method, headers=all_headers)

    def _call(self, method, path, body=None, query=None, raw=False):
        request = self._request(method, path, body, query)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout_s) as answer:
                text = answer.read().decode("utf-8")
        except urllib.error.HTTPError as error:
            raise _twin_error(error) from None
        if raw:
            return text
        return json.loads(text) if text else None

    # --- the run --------------------------------------------------------------------------
    def status(self):
        """GET /api/v1/status."""
        return self._call("GET", "/api/v1/status")

    def state(self):
        """GET /api/v1/state: the last state sample (503 before the first: TwinError)."""
        return self._call("GET", "/api/v1/state")

    def scenario(self):
        """GET /api/v1/scenario: {"config": ..., "pending": ...}."""
        return self._call("GET", "/api/v1/scenario")

    def put_scenario(self, config):
        """PUT /api/v1/scenario with a whole config document (applied at the episode's end)."""
        return self._call("PUT", "/api/v1/scenario", body=config)

    def scenarios(self):
        """GET /api/v1/scenarios."""
        return self._call("GET", "/api/v1/scenarios")

    def control(self, command, steps=None, seed=None):
        """POST /api/v1/control: start, pause, resume, step (steps=n), reset (seed=s) or stop."""
        body = {"command": command}
        if steps is not None:
            body["steps"] = steps
        if seed is not None:
            body["seed"] = seed
        return self._call("POST", "/api/v1/control", body=body)

    def start(self):
        return self.control("start")

    def pause(self):
        return self.control("pause")

    def resume(self):
        return self.control("resume")

    def step(self, steps=1):
        return self.control("step", steps=steps)

    def reset(self, seed=None):
        return self.control("reset", seed=seed)

    def stop(self):
        return self.control("stop")

    def episodes(self, run=None, limit=100, offset=0, dataframe=None):
        """The finished episodes (GET /api/v1/episodes) as a list of dicts, or a pandas
        DataFrame where pandas imports (dataframe=None: when it does; False: never)."""
        page = self._call("GET", "/api/v1/episodes", query={"run": run, "limit": limit, "offset": offset})
        rows = page["episodes"]
        if dataframe is False:
            return rows
        try:
            import pandas
        except ImportError:
            if dataframe:
                raise
            return rows
        return pandas.DataFrame(rows)

    def runs(self):
        """GET /api/v1/runs."""
        return self._call("GET", "/api/v1/runs")

    def metrics(self):
        """GET /api/v1/metrics."""
        return self._call("GET", "/api/v1/metrics")

    def stream(self, limit=None, last_event_id=None, timeout_s=None):
        """GET /api/v1/stream as a generator of {"id", "event", "data"} dicts (data parsed as
        JSON), `limit` events at most; the connection closes when the generator does."""
        headers = {"Accept": "text/event-stream"}
        if last_event_id is not None:
            headers["Last-Event-ID"] = str(last_event_id)
        request = self._request("GET", "/api/v1/stream", headers=headers)
        try:
            answer = urllib.request.urlopen(request, timeout=timeout_s or self.timeout_s)
        except urllib.error.HTTPError as error:
            raise _twin_error(error) from None
        with answer:
            count = 0
            event = {}
            for raw in answer:
                line = raw.decode("utf-8").rstrip("\r\n")
                if line == "":
                    if "data" in event:
                        event.setdefault("event", "message")
                        try:
                            event["data"] = json.loads(event["data"])
                        except ValueError:
                            pass
                        yield event
                        count += 1
                        if limit is not None and count >= limit:
                            return
                    event = {}
                elif line.startswith(":"):
                    continue
                else:
                    name, _, value = line.partition(":")
                    value = value[1:] if value.startswith(" ") else value
                    if name == "data":
                        event["data"] = event["data"] + "\n" + value if "data" in event else value
                    elif name in ("id", "event", "retry"):
                        event[name] = value

    # --- jobs -----------------------------------------------------------------------------
    def start_training(self, epochs, seed=None, config=None):
        """POST /api/v1/training: a training job; returns the job (id, url, state, ...)."""
        body = {"epochs": epochs}
        if seed is not None:
            body["seed"] = seed
        if config is not None:
            body["config"] = config
        return self._call("POST", "/api/v1/training", body=body)

    def training_jobs(self):
        """GET /api/v1/training: the jobs, newest first."""
        return self._call("GET", "/api/v1/training")["jobs"]

    def training(self, job_id):
        """GET /api/v1/training/{id}: one job with its curve (poll it for progress)."""
        return self._call("GET", f"/api/v1/training/{int(job_id)}")

    def cancel_training(self, job_id):
        """DELETE /api/v1/training/{id}."""
        return self._call("DELETE", f"/api/v1/training/{int(job_id)}")

    def evaluate(self, policy, episodes=None, seed=None, comm=None, power=None):
        """POST /api/v1/evaluations (the options of `isac eval`)."""
        body = {"policy": policy}
        for key, value in (("episodes", episodes), ("seed", seed), ("comm", comm), ("power", power)):
            if value is not None:
                body[key] = value
        return self._call("POST", "/api/v1/evaluations", body=body)

    def evaluation(self, evaluation_id):
        """GET /api/v1/evaluations/{id}: its state and, once finished, `result`."""
        return self._call("GET", f"/api/v1/evaluations/{int(evaluation_id)}")

    def checkpoints(self):
        """GET /api/v1/checkpoints."""
        return self._call("GET", "/api/v1/checkpoints")

    def set_policy(self, checkpoint):
        """POST /api/v1/policy: plays `checkpoint` (an id, a path or a training job's id)."""
        return self._call("POST", "/api/v1/policy", body={"checkpoint": checkpoint})


def _twin_error(error):
    text = error.read().decode("utf-8", "replace")
    try:
        problem = json.loads(text)
        if not isinstance(problem, dict):
            problem = {"detail": text}
    except ValueError:
        problem = {"detail": text}
    problem.setdefault("status", error.code)
    return TwinError(error.code, problem)
