"""The generated C of every example, in both formulations, is byte for byte the recorded one.

``tests/golden/generated_c.json`` holds the SHA-256 of every ``.c`` and ``.h`` file that
``generated_files`` makes for each example model (kernels, driver, header, API header). A change
that moves code around (a reorganisation, a refactoring) must leave all of them alone; a change
meant to alter the generated C regenerates the manifest with ``pytest --update-golden`` and says
why in its commit. tests/golden/pendulum2/ keeps the full text of one example for review.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from absgen.codegen.generate import generated_files
from absgen.model import load_model
from absgen.nlp.transcription import transcribe

REPO = Path(__file__).resolve().parent.parent
MANIFEST = REPO / "tests" / "golden" / "generated_c.json"
EXAMPLES = sorted(p for p in (REPO / "examples").glob("*.yaml") if p.stem != "bad")
QUICK = {"pendulum2", "cartpole"}
"""Examples whose C the quick tier checks (under a second each); every other example, the
quadruped's tens of seconds among them, is in the slow tier."""


def _cases() -> list[object]:
    return [pytest.param(path, formulation, id=f"{path.stem}-{formulation}",
                         marks=[] if path.stem in QUICK else [pytest.mark.slow])
            for path in EXAMPLES for formulation in ("absolute", "relative")]


def _c_digests(path: Path, formulation: str) -> dict[str, str]:
    files = generated_files(transcribe(load_model(path), formulation))
    return {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())
            if name.endswith((".c", ".h"))}


def test_every_example_is_recorded() -> None:
    recorded = json.loads(MANIFEST.read_text())
    expected = {f"{path.stem}/{f}" for path in EXAMPLES for f in ("absolute", "relative")}
    assert set(recorded) == expected, "run pytest --update-golden for a new or removed example"


@pytest.mark.compile
@pytest.mark.parametrize(("path", "formulation"), _cases())
def test_generated_c_is_the_recorded_c(path: Path, formulation: str, update_golden: bool) -> None:
    key = f"{path.stem}/{formulation}"
    actual = _c_digests(path, formulation)
    if update_golden:
        recorded = json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}
        recorded[key] = actual
        MANIFEST.write_text(json.dumps(recorded, indent=1, sort_keys=True) + "\n")
        return
    expected = json.loads(MANIFEST.read_text())[key]
    changed = sorted(name for name in expected.keys() | actual.keys() if expected.get(name) != actual.get(name))
    assert not changed, f"{key}: generated C differs from tests/golden/generated_c.json in {changed}"
