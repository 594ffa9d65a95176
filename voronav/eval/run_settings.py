"""What each run of a results file ran with: ``RESULTS.jsonl.runs.json``, beside the results.

A record names its run by an id only, a digest of the run's identity
(:func:`voronav.eval.identity.run_identity`: agent, seed, benchmark, episode set and every
setting that can change results). This file keeps the identities themselves, run id ->
identity, so that a run's settings can be read back from its results, and so that
``voronav report`` can name the rows of one agent by the settings that tell them apart
(``voronav-plus (agent.plus.unexplored_gain=false)``). ``voronav eval`` adds its run when it
starts, under the results file's lock; runs already listed stay as they are.

    {"runs": {"765c5c2f51bf": {"agent": "voronav-plus", "seed": 0, "settings": {...}}}}
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from voronav.eval.identity import identity_digest
from voronav.eval.results import ResultsFileError

SUFFIX = ".runs.json"


def runs_path(results: str | os.PathLike) -> Path:
    """The runs file of the results file ``results``: its name with ``.runs.json`` added."""
    return Path(f"{os.fspath(results)}{SUFFIX}")


def read_runs(results: str | os.PathLike) -> dict[str, dict]:
    """Run id -> identity of the runs file of ``results`` ({} when there is none);
    ResultsFileError naming the file when it is not such a file."""
    path = runs_path(results)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResultsFileError(f"{path}: not a runs file ({e}); delete it to start it again") from None
    runs = data.get("runs") if isinstance(data, dict) else None
    if not isinstance(runs, dict) or not all(isinstance(v, dict) for v in runs.values()):
        raise ResultsFileError(f"{path}: expected an object {{\"runs\": {{RUN_ID: {{...}}}}}}; delete it to start "
                               "it again")
    return runs


def record_run(results: str | os.PathLike, identity: dict) -> str:
    """Add the run of ``identity`` (a :func:`~voronav.eval.identity.run_identity`) to the runs
    file of ``results`` unless it is there, and return its id. The file is replaced whole
    (written beside it, then renamed), so a run killed meanwhile leaves the old one intact.
    Call it under the results file's lock: two writers would lose one another's run."""
    run = identity_digest(identity)
    runs = read_runs(results)
    if run not in runs:
        runs[run] = identity
        path = runs_path(results)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w") as f:
            f.write(json.dumps({"runs": runs}, indent=1, sort_keys=True) + "\n")
            f.flush()
            os.fsync(f.fileno())  # on disk before it replaces the old one, as the results lines are
        os.replace(tmp, path)
    return run


def run_identities(paths: Iterable[str | os.PathLike]) -> dict[str, dict]:
    """Run id -> identity over the runs files of all results ``paths`` (where they have one).
    A runs file that cannot be read is left out with a warning naming it: it only names rows."""
    out: dict[str, dict] = {}
    for p in paths:
        try:
            out.update(read_runs(p))
        except ResultsFileError as e:
            warnings.warn(f"{e}; its runs are named by run id", stacklevel=2)
    return out


def _flat(tree: Mapping, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flat(value, f"{name}."))
        else:
            out[name] = value
    return out


def settings_apart(identities: Sequence[dict]) -> list[str]:
    """For each identity, what sets it apart from the others: ``name=value`` for each setting
    (dotted, as ``--set`` takes it), ``seed``, ``benchmark`` or ``episodes`` whose value is
    not the same in all of them, joined by ", " (values as JSON: ``false``, ``0.5``,
    ``"rooms"``); a setting an identity lacks (a file of an older version) is not named for
    it. "" where nothing is left to name."""
    flats = []
    for identity in identities:
        flat = _flat({k: v for k, v in identity.items() if k not in ("agent", "settings")})
        flat.update(_flat(identity.get("settings", {})))
        flats.append(flat)
    names = sorted({n for f in flats for n in f})
    apart = [n for n in names if len({(n in f, json.dumps(f.get(n), sort_keys=True)) for f in flats}) > 1]
    return [", ".join(f"{n}={json.dumps(f[n])}" for n in apart if n in f) for f in flats]
