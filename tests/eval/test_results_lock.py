"""One writer per results file: the lock, its message, --wait, and two concurrent runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from voronav.eval.results import ResultsFileLocked, ResultsLock, ResultsWriter, read_results, result_key

REPO = Path(__file__).resolve().parents[2]
AGENT_PATH = "tests.eval.test_runner:WanderAgent"


def test_second_writer_is_refused_with_the_holders_pid(tmp_path):
    out = tmp_path / "r.jsonl"
    with ResultsWriter(out):
        assert json.loads((tmp_path / "r.jsonl.lock").read_text())["pid"] == os.getpid()
        with pytest.raises(ResultsFileLocked, match=rf"r.jsonl is being written by another run \(pid {os.getpid()} "):
            ResultsWriter(out)
    assert not (tmp_path / "r.jsonl.lock").exists() and not out.exists()  # nothing written: nothing left
    ResultsWriter(out).close()  # free again


def test_a_waiting_writer_gets_the_file_when_the_holder_is_done(tmp_path):
    out = tmp_path / "r.jsonl"
    holder = ResultsLock(out)
    got = threading.Event()

    def wait_for_it():
        with pytest.warns(UserWarning, match="waiting for it to finish"):
            lock = ResultsLock(out, wait=True)
        got.set()
        lock.release()

    waiter = threading.Thread(target=wait_for_it)
    waiter.start()
    time.sleep(0.3)
    assert not got.is_set()
    holder.release()  # removes the lock file: the waiter must notice and lock the new one
    waiter.join(10)
    assert got.is_set()


def test_a_stale_lock_file_does_not_block(tmp_path):
    out = tmp_path / "r.jsonl"
    (tmp_path / "r.jsonl.lock").write_text(json.dumps({"pid": 999999, "host": "gone", "started": "then"}))
    ResultsLock(out).release()  # the kernel dropped the dead holder's lock; its file is only a name


def _eval(out: Path, *extra: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "voronav.cli", "eval", "--houses", "generated:2:0", "--per-house", "3",
            "--agent", AGENT_PATH, "--quiet", "--out", str(out), "--set", "env.camera.width=64",
            "--set", "env.camera.height=48", "--set", "env.max_steps=30", *extra]
    return subprocess.Popen(args, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("wait", [True, False])
def test_two_concurrent_runs_never_record_an_episode_twice(tmp_path, wait):
    out = tmp_path / "r.jsonl"
    procs = [_eval(out, *(["--wait"] if wait else [])) for _ in range(2)]
    results = [(p.wait(120), *p.communicate()) for p in procs]
    codes = sorted(code for code, _, _ in results)
    records = read_results(out)
    keys = [result_key(r) for r in records]
    assert len(keys) == len(set(keys)) == 6, [err for _, _, err in results]
    if wait:
        assert codes == [0, 0]
        assert any("0 run now, 6 already" in stdout for _, stdout, _ in results)
    else:
        assert codes in ([0, 0], [0, 4])  # the second is refused, unless the first had already finished
        for code, _, err in results:
            if code == 4:
                assert "is being written by another run (pid" in err and "--wait" in err and "Traceback" not in err
