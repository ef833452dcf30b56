"""Shared fixtures: compiled solvers are built once per test session into a temporary folder.

Building takes seconds, so every test that needs a compiled pendulum asks for ``built`` and
gets the same folder. ``--update-golden`` rewrites the golden files instead of comparing.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Callable

import pytest

from absgen.build.pipeline import BuildReport, build
from absgen.model import Model, chain_model

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"


SLOW_FIXTURES = {
    "test_problem3d.py": ("drop", "swing_solvers"),  # the spatial monoped's drop test built and solved
                                                     # (≈ 70 s); a spatial swing in both formulations (≈ 8 s)
    "test_examples3d.py": ("drops",),      # both formulations of examples/monoped3d.yaml solved (≈ 15 s)
    "test_schemes.py": ("hop_builds",),    # hop2d built in every collocation scheme (≈ 10 s)
    "test_analysis_audit.py": ("records",),  # seeded compare solves with their audits (≈ 6 s)
    "test_audit.py": ("folders",),         # four models built, one with contacts in 3D (≈ 10 s)
}
"""Module fixtures that build and solve a large model: every test that asks for one is in the
slow tier (``pytest -m "not slow"`` leaves it out), so the quick tier never pays for the build."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if set(SLOW_FIXTURES.get(item.path.name, ())) & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite tests/golden/ from the current generator instead of comparing")


@pytest.fixture(scope="session")
def update_golden(request: pytest.FixtureRequest) -> bool:
    return bool(request.config.getoption("--update-golden"))


@pytest.fixture(scope="session", autouse=True)
def object_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Builds cache their compiled kernels (build_cffi.py's object cache) and templates
    (absgen.codegen.template_cache) in folders of this test session, not in the user's ~/.cache."""
    folder = tmp_path_factory.mktemp("objects")
    caches = {"ABSGEN_OBJECT_CACHE": folder, "ABSGEN_TEMPLATE_CACHE": tmp_path_factory.mktemp("templates")}
    previous = {name: os.environ.get(name) for name in caches}
    os.environ.update({name: str(path) for name, path in caches.items()})
    yield folder
    for name, value in previous.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


@pytest.fixture(scope="session")
def build_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("generated")


@pytest.fixture(scope="session")
def built(build_root: Path) -> Callable[..., BuildReport]:
    """``built(n, formulation, nodes=None)``: the compiled n-link chain, built once per session.

    The folder is ``<tmp>/pendulum{n}_{formulation}[_N{nodes}]`` and its C prefix the same name.
    """
    cache: dict[tuple[int, str, int | None], BuildReport] = {}

    def get(n: int, formulation: str, nodes: int | None = None) -> BuildReport:
        key = (n, formulation, nodes)
        if key not in cache:
            name = f"pendulum{n}_{formulation}" + (f"_N{nodes}" if nodes else "")
            cache[key] = build(chain(n), formulation=formulation, out=build_root, nodes=nodes, name=name)
        return cache[key]

    return get


def chain(n: int) -> Model:
    """The benchmark chain: n links of 1 kg, 0.5 m, torque limit 25 N·m, 40 nodes of 0.05 s."""
    return chain_model(n, torque_limit=25.0)
