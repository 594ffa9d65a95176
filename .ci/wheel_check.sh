#!/usr/bin/env bash
# The wheel as a user gets it: build a wheel and an sdist of the checkout, install the wheel in
# a fresh virtual environment outside the checkout, and run there what a user would: the
# examples' agent and scorer (by MODULE:ATTR and, installed as a package, by their entry-point
# names), the shipped prior, the offline MiniLM scorer, the Gymnasium env, `voronav report
# --html`, and a bad import path (one line, exit 2). Usage: .ci/wheel_check.sh PYTHON, PYTHON
# a Python with the `build` package (the checkout's venv).
set -euo pipefail
cd "$(dirname "$0")/.."
python="$1"
repo="$PWD"
work="$(mktemp -d /tmp/voronav-wheel.XXXXXX)"
trap 'rm -rf "$work"' EXIT
"$python" -m build --outdir "$work/dist" . >"$work/build.log" 2>&1 || { tail -30 "$work/build.log"; exit 1; }
if grep -iE "SetuptoolsDeprecationWarning|SetuptoolsWarning" "$work/build.log"; then
    echo "wheel check: the build warns (above)" >&2; exit 1
fi
wheel="$(ls "$work"/dist/voronav-*.whl)"
ls "$work"/dist/voronav-*.tar.gz >/dev/null
python3 -m venv "$work/venv"
pip="$work/venv/bin/pip"
"$pip" install -q torch==2.13.0 >>"$work/pip.log" 2>&1 || { tail -30 "$work/pip.log"; exit 1; }
"$pip" install -q "voronav[llm] @ file://$wheel" >>"$work/pip.log" 2>&1 || { tail -30 "$work/pip.log"; exit 1; }
cp "$repo"/examples/*.py "$work/"
cp -r "$repo/examples" "$work/examples-package"  # built there, leaving nothing in the checkout
cd "$work"  # outside the checkout: only the installed wheel can be imported
bin="$work/venv/bin"
small=(--benchmark small --limit 2 --quiet --set env.camera.width=80 --set env.camera.height=60)
PYTHONPATH="$work" "$bin/voronav" eval --agent minimal_agent:make_agent "${small[@]}" --out runs/agent.jsonl
PYTHONPATH="$work" "$bin/voronav" eval --agent voronav --llm room_scorer:make_scorer "${small[@]}" --out runs/scorer.jsonl
"$bin/voronav" eval --agent voronav-plus --llm prior "${small[@]}" --out runs/prior.jsonl
"$bin/voronav" eval --agent voronav "${small[@]}" --out runs/minilm.jsonl
# Installed as a package: the entry-point names.
"$pip" install -q --no-deps "$work/examples-package" >>"$work/pip.log" 2>&1 || { tail -30 "$work/pip.log"; exit 1; }
"$bin/voronav" eval --agent frontier-gain "${small[@]}" --out runs/installed_agent.jsonl
"$bin/voronav" eval --agent voronav --llm rooms "${small[@]}" --out runs/installed_scorer.jsonl
"$bin/python" step_env.py --steps 10 --frame frame.png
test -s frame.png
"$bin/voronav" report runs/*.jsonl --html page >report.md
test -s page/index.html
for name in minimal_agent:make_agent room_scorer:make_scorer frontier-gain rooms custom prior minilm; do
    grep -q -- "$name" report.md || { echo "wheel check: $name missing from the report" >&2; cat report.md; exit 1; }
    grep -q -- "$name" page/index.html || { echo "wheel check: $name missing from the results page" >&2; exit 1; }
done
set +e
"$bin/voronav" eval --agent no_such_module:make_agent "${small[@]}" --out runs/bad.jsonl 2>bad.txt
status=$?
set -e
if [ "$status" -ne 2 ] || [ "$(wc -l <bad.txt)" -ne 1 ]; then
    echo "wheel check: a bad import path gave status $status and this (expected exit 2, one line):" >&2
    cat bad.txt >&2; exit 1
fi
echo "wheel check passed: $(basename "$wheel") in a fresh venv ($(wc -l < runs/agent.jsonl) + $(wc -l < runs/scorer.jsonl) + $(cat runs/installed_*.jsonl | wc -l) episodes of outside code)"
