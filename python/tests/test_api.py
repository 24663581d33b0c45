"""The `grasp` package against the `grasp` command line: every function's
happy path and its bad input, diagnostics equal to `grasp check --format
json` byte for byte on the bundled examples and error examples."""

from __future__ import annotations

import inspect
import json
import os
import pathlib
import pickle
import threading
import time
from pathlib import Path

import pytest

import grasp

from conftest import REPO, run_cli

EXAMPLES = sorted(
    str(p.relative_to(REPO))
    for pattern in ("examples/*.grasp", "examples/repair/*.json")
    for p in REPO.glob(pattern)
)
ERRORS = sorted(
    str(p.relative_to(REPO))
    for p in REPO.glob("examples/errors/*")
    if p.suffix in (".grasp", ".json")
)


def test_the_readme_line() -> None:
    assert grasp.check("examples/blocks.grasp").ok is True


@pytest.mark.parametrize("path", EXAMPLES + ERRORS)
def test_check_equals_the_cli(cli: str, path: str) -> None:
    code, out, _ = run_cli(cli, "check", "--format", "json", path)
    report = grasp.check(path)
    assert report.to_json() == out
    assert report.ok == (code == 0)
    assert report.file == path
    assert [d.to_json() for d in report.diagnostics] == out.splitlines()
    assert report.codes == [json.loads(line)["code"] for line in out.splitlines()]


def test_check_against_a_demonstration_equals_the_cli(cli: str) -> None:
    demo = "examples/demo/demo.json"
    for task in ("examples/demo/task.json", "examples/demo/wrong_relation.json"):
        code, out, _ = run_cli(cli, "check", "--format", "json", task, "--demo", demo)
        report = grasp.check(task, demo=demo)
        assert report.to_json() == out
        assert report.ok == (code == 0)
    assert grasp.check("examples/demo/wrong_relation.json").ok is True
    r = grasp.Checker().check("examples/demo/wrong_relation.json", demo=Path(demo).read_text())
    assert r.codes == ["E0702"]
    with pytest.raises(TypeError):
        grasp.check("examples/demo/task.json", demo=3)  # type: ignore[arg-type]


def test_check_of_text_and_bytes_equals_check_of_the_file() -> None:
    path = "examples/errors/wrong_placement.grasp"
    text = Path(path).read_text()
    by_path = grasp.check(path)
    by_text = grasp.check(text, name=path)
    by_bytes = grasp.check(Path(path).read_bytes(), name=path)
    by_pathlike = grasp.check(pathlib.Path(path))
    assert by_path.to_json() == by_text.to_json() == by_bytes.to_json() == by_pathlike.to_json()
    assert grasp.check(text).file == "<text>"


def test_a_diagnostic_is_typed() -> None:
    r = grasp.check("examples/errors/wrong_placement.grasp", render=True)
    assert not r.ok and r.errors == 1 and r.warnings == 0 and len(r) == 1
    (d,) = r.diagnostics
    assert isinstance(d, grasp.Diagnostic)
    assert (d.code, d.severity, d.line, d.column) == ("E0502", "error", 12, 3)
    assert d.is_error
    assert d.message == "step 2: the code does not establish `left(a, b)`"
    assert d.help is not None and "within 0.01 m" in d.help
    assert [lab.line for lab in d.labels] == [12, 20]
    assert all(isinstance(lab, grasp.Label) and lab.file is None for lab in d.labels)
    assert d.counterexample == {"a": (0.3, 0.2, 0.03), "b": (0.5, 0.0, 0.03)}
    assert d.to_dict()["counterexample"] == {"a": [0.3, 0.2, 0.03], "b": [0.5, 0.0, 0.03]}
    assert r.rendered is not None and "E0502" in r.rendered and "left(a, b)" in r.rendered
    assert grasp.check("examples/blocks.grasp").rendered is None


def test_warnings_with_counterexamples() -> None:
    found = [d for p in ERRORS for d in grasp.check(p) if d.severity == "warning" and d.counterexample]
    assert found, "an error example with a verifier warning"
    for d in found:
        for centre in d.counterexample.values():  # type: ignore[union-attr]
            assert len(centre) == 3 and all(isinstance(v, float) for v in centre)


def test_options(cli: str) -> None:
    path = "examples/errors/wrong_placement.grasp"
    assert grasp.check(path, verify=False).ok
    _, out, _ = run_cli(cli, "check", "--format", "json", "--no-verify", path)
    assert grasp.check(path, verify=False).to_json() == out
    # The same solver timeout in both. (A 1 ms budget raced the clock once the
    # verifier proved this file in about 1 ms, and the API refuses 0 ms.)
    _, out, _ = run_cli(cli, "check", "--format", "json", "--timeout-ms", "1", "examples/long_horizon.grasp")
    assert grasp.check("examples/long_horizon.grasp", timeout_ms=1).codes == [
        json.loads(line)["code"] for line in out.splitlines()
    ]
    text = Path("examples/blocks.grasp").read_text()
    assert grasp.check(text, format="grasp").ok
    assert not grasp.check(text, format="longvil").ok  # not JSON


def test_prediction_with_its_task(cli: str) -> None:
    pred = "examples/errors/prediction_alone.json"
    _, alone, _ = run_cli(cli, "check", "--format", "json", pred)
    assert grasp.check(pred).to_json() == alone


def test_bad_arguments() -> None:
    with pytest.raises(TypeError, match="source must be"):
        grasp.check(123)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        grasp.check(None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="format"):
        grasp.check("examples/blocks.grasp", format=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown format"):
        grasp.check("examples/blocks.grasp", format="yaml")
    with pytest.raises(TypeError, match="timeout_ms"):
        grasp.check("examples/blocks.grasp", timeout_ms="100")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="timeout_ms"):
        grasp.check("examples/blocks.grasp", timeout_ms=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="timeout_ms"):
        grasp.check("examples/blocks.grasp", timeout_ms=-1)
    with pytest.raises(TypeError, match="verify"):
        grasp.check("examples/blocks.grasp", verify="yes")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="name"):
        grasp.check("use std::tabletop", name=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        grasp.check("examples/blocks.grasp", task=4.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="backend"):
        grasp.run("examples/blocks.grasp", backend="sim")
    with pytest.raises(TypeError):
        grasp.Checker(timeout_ms=None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="compat"):
        grasp.eval_programs("a.json", "b.json", compat="other")


def test_missing_files_and_directories() -> None:
    for f in (grasp.check, grasp.fmt, grasp.import_task, grasp.run, grasp.Checker().check):
        with pytest.raises(FileNotFoundError, match="no such file"):
            f("examples/no_such_file.grasp")  # type: ignore[operator]
        with pytest.raises(FileNotFoundError):
            f(pathlib.Path("no_such_file"))  # type: ignore[operator]
        with pytest.raises(IsADirectoryError):
            f("examples")  # type: ignore[operator]
    with pytest.raises(ValueError, match="cannot tell the format"):
        grasp.check("README.md")
    with pytest.raises(FileNotFoundError):
        grasp.check("examples/blocks.grasp", task="examples/no_such_task.json")
    with pytest.raises(FileNotFoundError):
        grasp.eval_programs("no_such.json", "examples/repair/wrong_reference.json")


def test_binary_data(cli: str) -> None:
    _, out, _ = run_cli(cli, "check", "--format", "json", "examples/errors/not_utf8.grasp")
    data = Path("examples/errors/not_utf8.grasp").read_bytes()
    assert grasp.check(data, name="examples/errors/not_utf8.grasp").to_json() == out
    for blob in (bytes(range(256)) * 64, b"\x00" * 1000, b"\xff\xfe\x00\x01", os.urandom(1 << 16)):
        r = grasp.check(blob)
        assert not r.ok and r.codes and all(c.startswith("E01") for c in r.codes[:1])
    with pytest.raises(grasp.ParseError) as e:
        grasp.fmt(bytes(range(256)))
    assert e.value.codes == ["E0102"]
    with pytest.raises(grasp.ParseError) as e:
        grasp.check("examples/blocks.grasp", task=b"\xff\xfe")
    assert e.value.codes == ["E0102"]


def test_ten_megabytes_of_text() -> None:
    for text in (
        "x" * (10 << 20),
        "// a comment\n" * ((10 << 20) // 13),
        "{" + '"id": "a",' * ((10 << 20) // 10) + "}",
        "(" * (10 << 20),
    ):
        t0 = time.monotonic()
        r = grasp.check(text)
        assert isinstance(r, grasp.Report)
        assert time.monotonic() - t0 < 60
        assert not r.ok or r.warnings


def test_fmt_equals_the_cli(cli: str) -> None:
    for path in EXAMPLES:
        _, out, _ = run_cli(cli, "fmt", path)
        assert grasp.fmt(path) == out, path
    assert grasp.fmt(Path("examples/blocks.grasp").read_text()) == Path("examples/blocks.grasp").read_text()


def test_fmt_of_a_syntax_error() -> None:
    with pytest.raises(grasp.ParseError) as e:
        grasp.fmt("examples/errors/syntax.grasp")
    assert e.value.codes == ["E0101", "E0101"]
    assert isinstance(e.value, grasp.GraspError)
    assert "not formatted: 2 syntax errors" in str(e.value)
    assert e.value.diagnostics[0].line > 0


def test_import_task_equals_the_cli(cli: str, small_suite: Path) -> None:
    for path in ["examples/repair/wrong_reference.json", "examples/errors/gpt4v_lenient.json", "examples/errors/prediction_alone.json"] + [
        str(p) for p in sorted(small_suite.glob("level*/*/task.json"))[:5]
    ]:
        _, out, err = run_cli(cli, "import", path)
        imported = grasp.import_task(path)
        assert imported.text == out == str(imported), path
        for d in imported.diagnostics:
            assert not d.is_error and d.code in err
    lenient = grasp.import_task("examples/errors/gpt4v_lenient.json")
    assert [d.code for d in lenient.diagnostics] and all(c.startswith("W") for c in (d.code for d in lenient.diagnostics))


def test_run_equals_the_cli(cli: str) -> None:
    for path in [p for p in EXAMPLES if p.endswith(".grasp")]:
        code, out, _ = run_cli(cli, "run", "--backend", "symbolic", "--format", "json", path)
        assert code == 0, path
        state = grasp.run(path)
        assert state == json.loads(out)
        assert set(state) == {"facts", "objects", "holding"}


def test_run_errors() -> None:
    with pytest.raises(grasp.CheckError) as e:
        grasp.run("examples/errors/wrong_placement.grasp")
    assert e.value.codes == ["E0502"] and "unchecked=True" in str(e.value)
    with pytest.raises(grasp.RunError) as r:
        grasp.run("examples/errors/wrong_placement.grasp", unchecked=True)
    assert r.value.codes == ["E0502"]
    assert r.value.state is not None and "right(a, b)" in r.value.state["facts"]
    with pytest.raises(grasp.RunError) as r:
        grasp.run("examples/errors/primitive_fails.grasp", unchecked=True)
    assert r.value.codes == ["E0504"] and r.value.state is None
    with pytest.raises(grasp.CheckError) as c:
        grasp.run("examples/errors/unknown_object.grasp", unchecked=True)
    assert c.value.codes and c.value.codes[0].startswith("E02")


def test_eval_programs_equals_the_cli(cli: str, small_suite: Path) -> None:
    task = next(iter(sorted(small_suite.glob("level2/*/task.json"))))
    pairs = [(str(m), str(task)) for m in sorted((task.parent / "mutants").glob("*.json"))]
    pairs.append((str(task), str(task)))
    pairs.append(("examples/repair/wrong_reference.json", "examples/repair/wrong_reference.fixed.json"))
    for pred, ref in pairs:
        for compat in (None, "longvil"):
            extra = ["--compat", "longvil"] if compat else []
            _, out, _ = run_cli(cli, "eval", "programs", "--pred", pred, "--ref", ref, "--format", "json", *extra)
            assert grasp.eval_programs(pred, ref, compat=compat) == json.loads(out), (pred, compat)
    same = grasp.eval_programs(str(task), str(task))
    assert same["n"] == 1 and same["ema"] == 1.0 and same["fsa"] == 1.0
    with pytest.raises(grasp.GraspError, match="both be files or both be directories"):
        grasp.eval_programs(str(task), str(small_suite))


def _verdict(r: grasp.Report) -> list:
    # A Checker keeps its solver context between calls, as `grasp check F1
    # F2 …` does in one process: the verdicts are the same as a fresh
    # check's, a counterexample the solver picks may be another one.
    return [(d.code, d.severity, d.line, d.column, d.counterexample is None) for d in r.diagnostics]


def test_checker_equals_check() -> None:
    c = grasp.Checker()
    for path in EXAMPLES + ERRORS:
        assert _verdict(c.check(path)) == _verdict(grasp.check(path)), path
    assert c.calls == len(EXAMPLES + ERRORS)
    quick = grasp.Checker(verify=False)
    assert quick.check("examples/errors/wrong_placement.grasp").ok
    assert repr(quick).startswith("Checker(verify=False")


def test_checker_pickles() -> None:
    c = grasp.Checker(timeout_ms=500, format="grasp")
    d = pickle.loads(pickle.dumps(c))
    assert isinstance(d, grasp.Checker) and repr(d) == repr(c)
    assert d.check(Path("examples/blocks.grasp").read_text()).ok


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_checker_reused_10000_times_does_not_grow() -> None:
    c = grasp.Checker()
    inputs = [
        Path("examples/errors/wrong_placement.grasp").read_text(),
        Path("examples/errors/unknown_object.grasp").read_text(),
        Path("examples/errors/syntax.grasp").read_text(),
        Path("examples/errors/not_utf8.grasp").read_bytes(),
    ]
    expected = [_verdict(grasp.check(x)) for x in inputs]
    for i in range(500):
        c.check(inputs[i % len(inputs)])
    before = _rss_bytes()
    for i in range(10_000):
        r = c.check(inputs[i % len(inputs)])
        if i % 997 == 0:
            assert _verdict(r) == expected[i % len(inputs)]
    grown = _rss_bytes() - before
    assert c.calls == 10_500
    assert grown < 16 << 20, f"RSS grew by {grown >> 20} MiB over 10 000 calls"


def test_checker_releases_the_gil() -> None:
    c = grasp.Checker()
    text = Path("examples/long_horizon.grasp").read_text()
    t0 = time.monotonic()
    c.check(text)
    one = time.monotonic() - t0
    done = threading.Event()
    spins = 0

    def work() -> None:
        for _ in range(3):
            c.check(text)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        spins += 1
    t.join()
    # With the GIL held through a check, this thread would not run at all
    # while one is under way.
    assert spins > 1000, (spins, one)


def test_one_checker_per_thread_agrees_with_serial() -> None:
    from concurrent.futures import ThreadPoolExecutor

    paths = EXAMPLES + ERRORS
    serial = [_verdict(grasp.check(p)) for p in paths]
    local = threading.local()

    def check(p: str) -> list:
        if not hasattr(local, "c"):
            local.c = grasp.Checker()
        return _verdict(local.c.check(p))

    with ThreadPoolExecutor(4) as pool:
        assert list(pool.map(check, paths)) == serial
    # Several threads on one instance are safe too (they take turns).
    shared = grasp.Checker()
    with ThreadPoolExecutor(4) as pool:
        assert list(pool.map(lambda p: _verdict(shared.check(p)), paths)) == serial


def test_deep_nesting_is_a_diagnostic_not_a_crash() -> None:
    for text in ("plan {" * 100_000, "[" * 1_000_000, "use std::tabletop\ncode { step 1 { moveto(" + "(" * 50_000 + " } }"):
        r = grasp.check(text)
        assert not r.ok
    r = grasp.check("[" * 100_000, format="longvil")
    assert not r.ok


def test_the_package_is_typed() -> None:
    root = Path(grasp.__file__).parent
    assert (root / "py.typed").is_file()
    assert (root / "_grasp.pyi").is_file()
    assert "site-packages" in str(root), "the installed wheel, not python/grasp"
    assert grasp.__version__
    for name in grasp.__all__:
        obj = getattr(grasp, name)
        if isinstance(obj, type) or inspect.isfunction(obj):
            assert obj.__doc__, name
