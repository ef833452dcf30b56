"""Hostile and malformed model files: every one is a clean ModelError, never a hang or traceback.

Three groups:

1. files that attack the reader itself (alias bombs, deep nesting, huge files, FIFOs, devices,
   non-UTF-8), each once through ``load_model`` and once through ``absgen check``;
2. a corpus made by mutating the example files (drop a field, wrong type, NaN/inf/1e308/-1/huge
   integers, hostile strings, duplicated keys, bad names, ...), and for examples with task.ipopt
   cases generated from the linked Ipopt's option table (every option a model file may not set:
   output_file, hsllib, derivative_test, ...; values such as linear_solver: ma27);
3. documents generated from the JSON Schema with hypothesis-jsonschema: ones that break it, and
   valid-by-schema ones the semantic checks and the builder must handle.

Each case must end within ``TIME_BOUND`` seconds (a generous bound: the point is "never hangs",
not speed), with exit code 1 and a message, no traceback, and nothing written to disk.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
import random
import re
import signal
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from absgen.cli.main import main
from absgen.model import ModelError, chain_yaml, load_model, parse_model, schema
from absgen.model.reading import MAX_FILE_BYTES, MAX_NESTING, MAX_YAML_NODES

ROOT = Path(__file__).resolve().parents[1]
PENDULUM2 = (ROOT / "examples" / "pendulum2.yaml").read_text(encoding="utf-8")
TIME_BOUND = 20.0
"""Seconds one case may take (they take well under one)."""


@contextlib.contextmanager
def bounded(seconds: float = TIME_BOUND) -> Iterator[None]:
    """Fail (TimeoutError) instead of hanging if the block runs longer than ``seconds``; the
    alarm also interrupts a blocking open() or read()."""
    def expire(signum: int, frame: object) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert time.monotonic() - start < seconds


def refused(path: Path | str, expected: str) -> ModelError:
    """``load_model(path)`` raises a ModelError whose text contains ``expected``, in time."""
    with bounded(), pytest.raises(ModelError) as info:
        load_model(path)
    assert expected in str(info.value), str(info.value)
    assert all(p.file == str(path) for p in info.value.problems)
    return info.value


def check_fails_cleanly(path: Path | str, expected: str) -> None:
    """``absgen check path`` exits 1 with ``expected`` in its output and no traceback, in time,
    and writes nothing in the current folder."""
    with tempfile.TemporaryDirectory() as folder, contextlib.chdir(folder):
        with bounded():
            result = CliRunner().invoke(main, ["check", str(path)])
        assert not any(Path(folder).iterdir())
    assert result.exit_code == 1, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert expected in result.output, result.output
    assert "Traceback" not in result.output


# --------------------------------------------------------------------------------------------
# 1. Attacks on the reader


def _alias_bomb(levels: int = 9, width: int = 9) -> str:
    """``levels`` anchors, each a list of ``width`` aliases of the one before: width**levels nodes."""
    lines = ["  a0: &a0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "bomb:\n" + "\n".join(lines) + "\n"


READER_ATTACKS: dict[str, tuple[str, str]] = {
    "alias_bomb": (PENDULUM2 + _alias_bomb(), f"too many YAML nodes: more than {MAX_YAML_NODES}"),
    "alias_bomb_in_a_known_field": (
        PENDULUM2.replace("task:\n", "task:\n" + "\n".join("  " + line for line in _alias_bomb().splitlines()) + "\n", 1),
        "too many YAML nodes"),
    "self_alias": (PENDULUM2 + "loop: &loop [*loop]\n", "the alias *loop is used inside its own anchor"),
    "deep_flow": (PENDULUM2 + "extra: " + "[" * 5000 + "]" * 5000 + "\n",
                  f"nested too deeply: more than {MAX_NESTING} levels"),
    "deep_block_mapping": (PENDULUM2 + "".join("  " * i + f"k{i}:\n" for i in range(400)) + "  " * 400 + "v: 1\n",
                           "nested too deeply"),
    "deep_through_aliases": (
        PENDULUM2 + "".join(f"d{i}: &d{i} [*d{i - 1}]\n" if i else "d0: &d0 [1]\n" for i in range(40)),
        "nested too deeply"),
    "many_aliases": (PENDULUM2 + "s: &s 1\nlist: [" + ", ".join(["*s"] * 1000) + "]\n", "too many aliases"),
    "many_nodes": (PENDULUM2 + "extra: [" + ",".join(["1"] * 100_000) + "]\n", "too many YAML nodes"),
    "ten_megabytes_of_comments": (PENDULUM2 + ("# " + "x" * 78 + "\n") * (10 * 2**20 // 80),
                                  f"larger than {MAX_FILE_BYTES} bytes"),
    "just_over_the_size_limit": (PENDULUM2 + "#" * (MAX_FILE_BYTES - len(PENDULUM2)) + "\n",
                                 "larger than"),
    "integer_of_5000_digits": (PENDULUM2.replace("\ntask:\n", "\ntask:\n  ipopt:\n    max_iter: 1" + "0" * 4999 + "\n", 1),
                               ":47: an integer of 5000 digits: a model file's integers have at most 1000"),
    "negative_integer_of_half_a_million_digits": (PENDULUM2 + "extra: -" + "9" * (10**6 // 2) + "\n",
                                                  "an integer of 500000 digits"),
}


@pytest.fixture(scope="module")
def attack_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("attacks")
    files = {}
    for name, (text, _) in READER_ATTACKS.items():
        files[name] = folder / f"{name}.yaml"
        files[name].write_text(text, encoding="utf-8")
    return files


@pytest.mark.parametrize("name", sorted(READER_ATTACKS))
def test_reader_attack_is_refused(name: str, attack_files: dict[str, Path]) -> None:
    refused(attack_files[name], READER_ATTACKS[name][1])


@pytest.mark.parametrize("name", sorted(READER_ATTACKS))
def test_reader_attack_fails_check_cleanly(name: str, attack_files: dict[str, Path]) -> None:
    check_fails_cleanly(attack_files[name], READER_ATTACKS[name][1])


@pytest.mark.slow
def test_reader_attack_in_parse_model_is_refused() -> None:
    for name, (text, expected) in READER_ATTACKS.items():
        with bounded(), pytest.raises(ModelError, match=re.escape(expected)):
            parse_model(text, source=name)


def test_a_file_just_under_the_size_limit_of_comments_loads() -> None:
    padding = "# " + "x" * 77 + "\n"
    text = PENDULUM2 + padding * ((MAX_FILE_BYTES - len(PENDULUM2)) // len(padding))
    assert len(text.encode()) <= MAX_FILE_BYTES
    with bounded():
        assert parse_model(text).name == "pendulum2"


def test_a_few_aliases_are_still_fine() -> None:
    text = PENDULUM2.replace("  upper:\n", "  upper: &link\n", 1)
    with bounded():
        parse_model(text)


def test_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "model.yaml"
    os.mkfifo(fifo)
    refused(fifo, "it is a FIFO (named pipe), not a regular file")
    check_fails_cleanly(fifo, "not a regular file")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "/dev/null"])
def test_device_is_refused(device: str) -> None:
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    refused(device, "it is a character device, not a regular file")
    check_fails_cleanly(device, "not a regular file")


def test_directory_is_refused(tmp_path: Path) -> None:
    refused(tmp_path, "it is a directory, not a regular file")


def test_non_utf8_is_refused_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(PENDULUM2.replace("# kg", "# k\xe9", 1).encode("latin-1"))
    error = refused(path, "it is not UTF-8 text (byte 0xe9)")
    assert error.problems[0].line == 20
    check_fails_cleanly(path, "not UTF-8")


def test_binary_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "binary.yaml"
    path.write_bytes(bytes(range(256)) * 16)
    refused(path, "not UTF-8")
    check_fails_cleanly(path, "not UTF-8")


# --------------------------------------------------------------------------------------------
# 2. A corpus of mutated example files

EXAMPLE_FILES = sorted(p for p in (ROOT / "examples").glob("*.yaml") if p.name != "bad.yaml")
HUGE_INT = 10**400
HOSTILE_STRINGS = ["../escape", "a b", "robot\n", "x" * 300, "", "kn\u00e9e", "\u202eevil", "${HOME}",
                   "%s%n%x", "'; rm -rf /", "<script>", "\\\\", "\t", "int", "class", "acro__bot", "_hip"]
BAD_KEYS = ["acro__bot", "acro_", "_acro", "1bad", "a b", "../escape", ".", "robot\n", "x" * 300,
            "int", "class", "r\u00f6bot"]
REQUIRED: dict[tuple[str, ...], tuple[str, ...]] = {
    (): ("name", "dimension", "formulation", "bodies", "joints", "task"),
    ("bodies", "*"): ("mass", "length"),
    ("joints", "*"): ("parent", "child"),
    ("contacts", "*"): ("body",),
    ("task",): ("nodes", "time_step", "initial", "final"),
    ("task", "initial"): ("q",),
}
"""Fields that may not be left out (task.final.q only may, when task.distance is given)."""
ENTRY_SECTIONS = ("bodies", "joints", "contacts")
CORPUS_PER_FILE = 80
"""Cases drawn (with a fixed seed) from each example's mutations, to keep the run short."""


def _example_data(path: Path) -> dict[str, Any]:
    return YAML(typ="safe", pure=True).load(path.read_text(encoding="utf-8"))


def _dump(data: Any) -> str:
    """``data`` as one line of flow-style YAML (ruamel's dumper is 40x slower; this one writes
    .nan/.inf as YAML floats, which JSON cannot, and escapes what YAML may not hold raw)."""
    if data is None:
        return "null"
    if isinstance(data, bool):
        return "true" if data else "false"
    if isinstance(data, int):
        return str(data)
    if isinstance(data, float):
        return ".nan" if math.isnan(data) else ".inf" if data == math.inf else "-.inf" if data == -math.inf else repr(data)
    if isinstance(data, str):
        return '"' + "".join(_escaped(ch) for ch in data) + '"'
    if isinstance(data, list):
        return "[" + ", ".join(_dump(v) for v in data) + "]"
    return "{" + ", ".join(f"{_dump(k)}: {_dump(v)}" for k, v in data.items()) + "}"


def _escaped(ch: str) -> str:
    """One character inside a YAML double-quoted string."""
    if ch in '"\\':
        return "\\" + ch
    if ch.isprintable() and ch.isascii() or ch.isprintable() and ord(ch) > 0xA0:
        return ch
    return f"\\u{ord(ch):04x}" if ord(ch) <= 0xFFFF else f"\\U{ord(ch):08x}"


def _dotted(path: tuple[Any, ...]) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in path).lstrip(".")


def _leaves(node: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, path + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _leaves(value, path + (i,))
    else:
        yield path, node


def _mappings(node: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    if isinstance(node, dict):
        yield path
        for key, value in node.items():
            yield from _mappings(value, path + (key,))


def _set(data: Any, path: tuple[Any, ...], value: Any) -> Any:
    """A deep copy of ``data`` with the field at ``path`` replaced (or removed, for _DROP)."""
    copy_ = copy.deepcopy(data)
    node = copy_
    for key in path[:-1]:
        node = node[key]
    if value is _DROP:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return copy_


_DROP = object()


def _number_mutations(path: tuple[Any, ...]) -> list[tuple[str, Any]]:
    """Replacements for a number that no field accepts there."""
    fields = {k for k in path if isinstance(k, str)}
    swaps: list[tuple[str, Any]] = [("nan", math.nan), ("1e308", 1e308), ("-1e308", -1e308),
                                    ("huge_int", HUGE_INT), ("-huge_int", -HUGE_INT), ("text", "abc"),
                                    ("bool", True), ("list", [1, 2]), ("mapping", {"a": 1})]
    if not fields & {"range", "torque_limit", "final_bounds"}:  # final bounds take both infinities
        swaps += [("inf", math.inf), ("-inf", -math.inf)]
    elif "torque_limit" in fields:
        swaps.append(("-inf", -math.inf))
    return swaps


def _string_mutations(path: tuple[Any, ...]) -> list[tuple[str, Any]]:
    """Replacements for a string (a name, a word, a body reference) that are never valid there."""
    swaps = [(f"str{i}", s) for i, s in enumerate(HOSTILE_STRINGS)]
    if not {"initial", "final"} & set(path):  # a number is a valid boundary entry
        swaps += [("int", 5), ("float", 1.5), ("list", ["a"]), ("null", None)]
    return swaps


def _mutations(path: Path) -> Iterator[tuple[str, Callable[[], str], str]]:
    """(case id, a function making the mutated YAML text, text the error must contain) for one
    example file; the text is made only for the cases drawn."""
    data = _example_data(path)
    stem = path.stem
    for where, value in _leaves(data):
        if isinstance(value, bool):
            swaps = [("yes", "yes"), ("two", 2), ("null", None)]
        elif isinstance(value, (int, float)):
            swaps = _number_mutations(where)
        else:
            swaps = _string_mutations(where)
        for kind, new in swaps:
            yield f"{stem}:{_dotted(where)}:{kind}", lambda w=where, v=new: _dump(_set(data, w, v)), _dotted(where)
    for where in _mappings(data):
        pattern = tuple("*" if len(where) == 2 and where[0] in ENTRY_SECTIONS else k for k in where)
        for key in REQUIRED.get(pattern, ()):
            if key in _get(data, where):
                yield (f"{stem}:{_dotted(where + (key,))}:drop", lambda w=where + (key,): _dump(_set(data, w, _DROP)),
                       f"missing required field '{key}'")
        if where not in {(s,) for s in ENTRY_SECTIONS}:
            # task.ipopt's keys are Ipopt's option names, which only Ipopt can refuse
            unknown = ("task.ipopt.colour: not an option of the linked Ipopt" if where == ("task", "ipopt")
                       else "unknown field 'colour'")
            yield (f"{stem}:{_dotted(where)}:unknown_field", lambda w=where + ("colour",): _dump(_set(data, w, 1)),
                   unknown)
    for section in ENTRY_SECTIONS:
        for i, entry in enumerate(data.get(section, {})):
            for j, bad in enumerate(BAD_KEYS):
                yield (f"{stem}:{section}.{entry}:rename{j}", lambda sec=section, e=entry, b=bad: _renamed(data, sec, e, b),
                       "expected a name of ASCII letters")
    text = path.read_text(encoding="utf-8").splitlines(keepends=True)
    for number, line in enumerate(text):
        if re.match(r"^\s+[a-z_]+: [^\s#]", line):
            doubled = "".join(text[:number + 1] + [line] + text[number + 1:])
            yield f"{stem}:line{number + 1}:duplicate_key", lambda t=doubled: t, "invalid YAML"
    for kind, document in (("list", "- 1\n- 2\n"), ("scalar", "just text\n"), ("empty", ""), ("null", "~\n")):
        yield f"{stem}:document:{kind}", lambda t=document: t, "expected a mapping"


def _renamed(data: dict[str, Any], section: str, entry: str, name: str) -> str:
    """The document with ``section.entry`` renamed to ``name`` (its references left as they were)."""
    renamed = copy.deepcopy(data)
    renamed[section] = {name if k == entry else k: v for k, v in data[section].items()}
    return _dump(renamed)


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        data = data[key]
    return data


def _corpus() -> list[tuple[str, str, str]]:
    cases = []
    for path in EXAMPLE_FILES:
        every = list(_mutations(path))
        drawn = random.Random(f"absgen-{path.stem}").sample(every, min(CORPUS_PER_FILE, len(every)))
        cases += [(case_id, make(), expected) for case_id, make, expected in drawn]
    return cases


IPOPT_CASES_PER_FILE = 24
"""Cases drawn from each example's generated task.ipopt mutations (the full sweep over the option
table, in one process, is tests/test_model_ipopt_allowlist.py)."""


def _ipopt_mutations(path: Path) -> Iterator[tuple[str, Callable[[], str], str]]:
    """Cases generated from the linked Ipopt's option table for an example with task.ipopt: every
    option a model file may not set (with a value Ipopt takes), every value a value-restricted
    allowed option may not take, and a 400-digit integer for every allowed numeric option."""
    from helpers import valid_option_value

    from absgen.model.ipopt_options import casadi_ipopt_options
    from absgen.runtime import MODEL_FILE_OPTIONS

    data, table = _example_data(path), casadi_ipopt_options()
    if "ipopt" not in data["task"] or table is None:
        return
    stem = path.stem

    def case(kind: str, name: str, value: Any, expected: str) -> tuple[str, Callable[[], str], str]:
        return (f"{stem}:task.ipopt.{name}:{kind}", lambda: _dump(_set(data, ("task", "ipopt", name), value)),
                f"task.ipopt.{name}: {expected}")

    for name, entry in sorted(table.items()):
        allowed = MODEL_FILE_OPTIONS.get(name, ())
        if name not in MODEL_FILE_OPTIONS:
            yield case("refused_option", name, valid_option_value(name, entry), "a model file may not set this option")
        elif allowed and entry["type"] == "string":
            for value in entry["values"]:
                if value not in allowed:
                    yield case(f"refused_value_{value}", name, value, "a model file may set it only to")
        elif entry["type"] in ("integer", "real"):
            yield case("huge_int", name, HUGE_INT, "expected a")


def _ipopt_corpus() -> list[tuple[str, str, str]]:
    cases = []
    for path in EXAMPLE_FILES:
        every = list(_ipopt_mutations(path))
        drawn = random.Random(f"absgen-ipopt-{path.stem}").sample(every, min(IPOPT_CASES_PER_FILE, len(every)))
        cases += [(case_id, make(), expected) for case_id, make, expected in drawn]
    return cases


CORPUS = _corpus() + _ipopt_corpus()


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=lambda p: p.stem)
def test_the_flow_dumper_round_trips(path: Path) -> None:
    data = _example_data(path)
    tricky = {**data, "extra": ["robot\n", "kn\u00e9e", "\u202e", "\\\"", math.inf, -math.inf, 1e308, 10**400, None, True]}
    assert YAML(typ="safe", pure=True).load(_dump(tricky)) == tricky


def test_the_corpus_is_large_and_varied() -> None:
    assert len(CORPUS) >= 200
    kinds = {re.sub(r"^(str|rename)\d+$", r"\1", case_id.rsplit(":", 1)[1]) for case_id, _, _ in CORPUS}
    assert {"nan", "1e308", "huge_int", "text", "drop", "unknown_field", "rename", "duplicate_key", "str"} <= kinds
    assert any(kind in ("refused_option", "huge_int") or kind.startswith("refused_value")
               for case_id, _, _ in CORPUS if ":task.ipopt." in case_id for kind in [case_id.rsplit(":", 1)[1]])


@pytest.mark.slow
@pytest.mark.parametrize("case_id, text, expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_mutated_example_fails_check_cleanly(case_id: str, text: str, expected: str, tmp_path: Path) -> None:
    path = tmp_path / "model.yaml"
    path.write_text(text, encoding="utf-8")
    check_fails_cleanly(path, expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.yaml"]


# --------------------------------------------------------------------------------------------
# 3. Documents generated from the JSON Schema
#
# hypothesis-jsonschema 0.23 does not run with this hypothesis (it calls the removed
# ``conjecture.utils.many``), so the strategy is built here from the keywords schema.json uses.

SETTINGS = settings(max_examples=40, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


def _inline(node: Any, root: dict[str, Any]) -> Any:
    """The schema with every ``$ref`` (a JSON pointer into ``root``) replaced by its target
    (siblings of the ``$ref`` win)."""
    if isinstance(node, dict):
        while "$ref" in node:
            target = root
            for part in node["$ref"].removeprefix("#/").split("/"):
                target = target[part]
            node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
        return {k: _inline(v, root) for k, v in node.items() if k != "$defs"}
    if isinstance(node, list):
        return [_inline(v, root) for v in node]
    return node


def _merged(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``extra`` merged in, mappings merged key by key (``extra`` wins elsewhere)."""
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _conditional(node: dict[str, Any]) -> st.SearchStrategy[Any]:
    """An ``if`` on one field's ``const`` (the model's dimension, a 2D joint's type): documents
    of the ``then`` branch with that field set to the constant, or of the ``else`` branch with
    any other allowed value (or none, if the field is optional)."""
    base = {k: v for k, v in node.items() if k not in ("if", "then", "else")}
    if "properties" not in node["if"]:  # a robot file (``robot`` given) needs a real URDF: none
        (absent,) = node["if"]["required"]
        otherwise = _merged(base, node["else"])
        otherwise["properties"] = {k: v for k, v in otherwise["properties"].items() if k != absent}
        return _from_schema({**otherwise, "required": [*base["required"], *node["else"]["required"]]})
    ((key, condition),) = node["if"]["properties"].items()
    then, otherwise = _merged(base, node["then"]), _merged(base, node.get("else", {}))
    allowed = then.get("properties", {}).get(key, {}).get("enum", [condition["const"]])
    then = _merged(then, {"properties": {key: {"enum": [condition["const"]]}}})
    then["required"] = sorted({*then.get("required", []), key})
    rest = [v for v in otherwise.get("properties", {}).get(key, {}).get("enum", allowed) if v != condition["const"]]
    otherwise = _merged(otherwise, {"properties": {key: {"enum": rest}}})
    return st.one_of(_from_schema(then), _from_schema(otherwise))


def _from_schema(node: dict[str, Any]) -> st.SearchStrategy[Any]:
    """Documents valid against ``node`` (an inlined part of schema.json)."""
    if "if" in node:
        return _conditional(node)
    if "enum" in node:
        return st.sampled_from(node["enum"])
    if "anyOf" in node:
        return st.one_of([_from_schema(branch) for branch in node["anyOf"]])
    kind = node.get("type")
    if isinstance(kind, list):  # e.g. a joint's range: [lower, upper] or a mapping per coordinate
        return st.one_of([_from_schema({**node, "type": one}) for one in kind])
    if kind == "object" and "properties" in node:
        required = node.get("required", [])
        return st.fixed_dictionaries(
            {k: _from_schema(node["properties"][k]) for k in required},
            optional={k: _from_schema(v) for k, v in node["properties"].items() if k not in required},
        ).filter(lambda d: len(d) >= node.get("minProperties", 0))
    if kind == "object":
        return st.dictionaries(_from_schema(node["propertyNames"]), _from_schema(node["additionalProperties"]),
                               min_size=node.get("minProperties", 0), max_size=4)
    if kind == "array":
        return st.lists(_from_schema(node["items"]), min_size=node.get("minItems", 0),
                        max_size=node.get("maxItems", 6))
    if kind in ("number", "integer"):
        return _numbers(node)
    if kind == "string" and "pattern" in node:
        forbidden = set(node.get("not", {}).get("enum", []))
        return st.from_regex(node["pattern"].strip("^$"), fullmatch=True).filter(
            lambda s: len(s) <= node.get("maxLength", 100) and s not in forbidden)
    if kind == "string":
        return st.text(max_size=12)
    if kind == "boolean":
        return st.booleans()
    if kind == "null":  # e.g. a body's roll_limit: null (no bound)
        return st.none()
    raise AssertionError(f"schema part the generator does not know: {node}")


def _numbers(node: dict[str, Any]) -> st.SearchStrategy[Any]:
    """Numbers inside the schema's bounds (integers too, for a number field)."""
    low = node.get("minimum", node.get("exclusiveMinimum"))
    high = node.get("maximum", node.get("exclusiveMaximum"))
    if node["type"] == "integer":
        return st.integers(min_value=low, max_value=high)
    floats = st.floats(min_value=low, max_value=high, exclude_min="exclusiveMinimum" in node,
                       exclude_max="exclusiveMaximum" in node, allow_nan=False, allow_infinity=False)
    low_int = None if low is None else math.floor(low) + 1
    high_int = None if high is None else math.ceil(high) - 1
    if low_int is not None and high_int is not None and low_int > high_int:
        return floats
    return st.one_of(floats, st.integers(min_value=low_int, max_value=high_int))


SCHEMA = schema()
INLINED = _inline(SCHEMA, SCHEMA)
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)
VALID_DOCUMENTS = _from_schema(INLINED)
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8)


def _loads_or_refuses(document: Any) -> Any:
    """parse_model of ``document`` (as YAML text): a Model, or a ModelError with problems; any
    other exception, or a hang, fails the test."""
    text = _dump(document)
    with bounded():
        try:
            return parse_model(text, source="generated.yaml")
        except ModelError as exc:
            assert exc.problems and all(p.message for p in exc.problems)
            assert all("\n" not in str(p) for p in exc.problems)
            return exc


@pytest.mark.slow
@SETTINGS
@given(VALID_DOCUMENTS)
def test_schema_valid_documents_load_or_are_refused(document: dict[str, Any]) -> None:
    assert not list(VALIDATOR.iter_errors(document))  # the generator keeps the schema
    _loads_or_refuses(document)


@st.composite
def _consistent_documents(draw: st.DrawFn) -> dict[str, Any]:
    """A schema-valid document rewired into a chain (each joint's child a body, its parent the
    body before), with boundary lists of the right length: these reach the builder."""
    document = draw(VALID_DOCUMENTS)
    bodies = list(document["bodies"])
    specs = list(document["joints"].values())
    joints = {}
    for i, body in enumerate(bodies):
        spec = dict(specs[i % len(specs)])
        spec.pop("type", None)
        spec.update(parent="world" if i == 0 else bodies[i - 1], child=body)
        joints[f"j{i}"] = spec
    document["joints"] = joints
    document.pop("contacts", None)
    task = document["task"]
    task.pop("distance", None)
    for which in ("initial", "final"):
        state = task.setdefault(which, {})
        for key in ("q", "v"):
            values = state.get(key)
            if isinstance(values, list):
                state[key] = (values * len(bodies))[:len(bodies)] if values else [0.0] * len(bodies)
        state.setdefault("q", [0.0] * len(bodies))
    return document


@pytest.mark.slow
@SETTINGS
@given(_consistent_documents())
def test_consistent_documents_build_or_are_refused(document: dict[str, Any]) -> None:
    result = _loads_or_refuses(document)
    if not isinstance(result, ModelError):
        assert len(result.bodies) == len(document["bodies"])
        assert all(math.isfinite(x) for b in result.bodies for x in (b.mass, b.length, *b.com, *b.inertia))


@st.composite
def _broken_documents(draw: st.DrawFn) -> Any:
    """A schema-valid document with one field (or one key) replaced by arbitrary JSON-like data."""
    document = draw(VALID_DOCUMENTS)
    places = [path for path, _ in _leaves(document)] + list(_mappings(document))
    place = draw(st.sampled_from(places))
    if not place:
        return draw(JSON_VALUES)
    return _set(document, place, draw(JSON_VALUES))


@pytest.mark.slow
@SETTINGS
@given(_broken_documents())
def test_documents_that_break_the_schema_are_refused(document: Any) -> None:
    result = _loads_or_refuses(document)
    if list(VALIDATOR.iter_errors(document)):
        assert isinstance(result, ModelError)


# --------------------------------------------------------------------------------------------
# Sizes through absgen check (the estimate itself is tested in test_model.py)

SIZE_ATTACKS: dict[str, tuple[str, str]] = {
    "a_billion_nodes": (PENDULUM2.replace("nodes: 50", "nodes: 1000000000", 1),
                        "task.nodes: expected an integer <= 10000, got 1000000000"),
    "a_200_link_chain": (chain_yaml(200), "bodies: expected at most 64 entries, got 200"),
    "a_40_link_chain": (chain_yaml(40, formulation="relative"), "is too large to build here"),
}


@pytest.mark.parametrize("name", sorted(SIZE_ATTACKS))
def test_too_large_model_fails_check_cleanly(name: str, tmp_path: Path) -> None:
    text, expected = SIZE_ATTACKS[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    check_fails_cleanly(path, expected)
