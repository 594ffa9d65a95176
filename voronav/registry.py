"""Agents and scorers from outside the project: ``MODULE:ATTR`` import paths and the entry-point
groups installed packages register names in.

``voronav eval --agent`` and ``--llm`` take a built-in name, a name an installed package
registers in the entry-point group :data:`AGENT_GROUP` or :data:`SCORER_GROUP` (in its
``pyproject.toml``: ``[project.entry-points."voronav.agents"] my-agent = "my_pkg:make_agent"``),
or ``MODULE:ATTR`` naming a factory in any importable module. Either way the factory takes the
run's :class:`voronav.settings.Settings` and returns the agent or scorer. Built-in names win
over a package's name that is the same.
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points

from voronav.errors import InputError

AGENT_GROUP = "voronav.agents"  # factories settings -> Agent (voronav.planning.agent_api)
SCORER_GROUP = "voronav.scorers"  # factories settings -> SemanticScorer (voronav.planning.scoring)

_IMPORT_PATH = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")


def is_import_path(spec: str) -> bool:
    """Whether ``spec`` reads as ``MODULE:ATTR`` (dotted module, dotted attribute)."""
    return _IMPORT_PATH.fullmatch(spec) is not None


def registered(group: str) -> dict[str, EntryPoint]:
    """The names installed packages register in entry-point ``group``, by name."""
    return {ep.name: ep for ep in entry_points(group=group)}


def load_factory(spec: str, group: str, what: str) -> Callable:
    """The callable that ``spec`` names: an entry point's name in ``group`` or ``MODULE:ATTR``.
    ``what`` ("agent", "scorer") words the errors. InputError, one line naming ``spec`` and the
    cause, when it cannot be imported or is not callable (whether the factory returns the right
    thing is checked where it is called)."""
    entry = registered(group).get(spec)
    if entry is None and not is_import_path(spec):
        names = sorted(registered(group))
        raise InputError(f"{what} {spec!r}: not a registered name ({group}: {', '.join(names) or 'none installed'}) "
                         "and not MODULE:ATTR")
    where = f" [entry point {entry.value!r} in {group}]" if entry is not None else ""
    module, _, attr = (entry.value if entry is not None else spec).partition(":")
    try:
        factory = importlib.import_module(module.strip())
        for name in attr.strip().split("."):
            factory = getattr(factory, name)
    except Exception as exc:  # a module that fails while importing is the user's error too
        raise InputError(f"{what} {spec!r}: cannot import {attr.strip()!r} from module {module.strip()!r} "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())}){where}") from None
    if not callable(factory):
        raise InputError(f"{what} {spec!r}: {module}.{attr} is a {type(factory).__name__}, not a factory "
                         f"(a callable settings -> {what}){where}")
    try:
        inspect.signature(factory).bind(None)  # one argument, the settings
    except TypeError:
        raise InputError(f"{what} {spec!r}: {module}.{attr}{inspect.signature(factory)} cannot be called with one "
                         f"argument; expected a factory settings -> {what}{where}") from None
    except ValueError:  # no signature to read (some builtins): the call will tell
        pass
    return factory
