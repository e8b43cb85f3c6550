"""Seeded fuzz test: mutated model files, scenario files and command lines.

Every case must end in exit code 0 or 2 (never 3, an internal error), with a
one-line error and no traceback, within a hang guard. The mutations are drawn
from the classes of hostile input the limits in ``docs/model-files.md`` and
``docs/scenarios.md`` are there for: huge and non-finite numbers, long integer
literals, deep nesting, control characters, byte-order marks, comments in
expressions, keywords as names, non-affine and non-real expressions, zero
divisors, truncated files and junk options. The generator is seeded, so a
failure names a case that replays exactly (``CASE=<n>`` in the message).
"""

from __future__ import annotations

import contextlib
import io
import random
import resource
import signal
from importlib import resources
from pathlib import Path

import pytest

from adaptrack import AdaptrackError
from adaptrack.cli import main
from adaptrack.scenarios import load_scenario

SEED = 20261217
N_MODEL, N_SCENARIO, N_ARGV = 250, 200, 100
#: A case that runs longer than this is a hang (a guard, not a timing measurement).
HANG_GUARD_S = 60
#: Growth of the peak resident memory over all cases (a guard against a blow-up).
MEMORY_GUARD_BYTES = 2 * 2**30

#: Bundled plants mutated (not flexible_arm_2link: a valid mutation of it is analysed
#: correctly, but its symbolic analysis takes about 20 s, too long for a fuzz case).
PLANTS = ["ex3_2_1", "ex3_8_1", "ex4_3_1", "ex6_3_1", "ex7_3_1"]
SCENARIO = """\
name = "fuzz"
plant = "ex3_8_1"
[reference]
kind = "sinusoid"
amplitude = 0.25
frequency = 2.0
[simulation]
t_final = 1.0
n_points = 101
x0 = [0.0, 0.0]
[[design]]
label = "adaptive"
method = "mrac"
gains = [-2.0, -1.0]
Gamma = 1.0
P0 = 1.0
phat0 = [[2.0], [5.0]]
[[claim]]
id = "c"
text = "converges"
check = { kind = "all_of", checks = [{ kind = "converges", runs = "adaptive", below = 0.1 }] }
"""
EXPRESSION_SCENARIO = SCENARIO.replace(
    'kind = "sinusoid"\namplitude = 0.25\nfrequency = 2.0',
    'kind = "expression"\nexpression = "sin(t)"',
)
NUMBERS = [
    "1" + "0" * 309,
    "-1" + "0" * 400,
    "1" + "0" * 4400,
    "nan",
    "inf",
    "-inf",
    "5e-324",
    "1e308",
    "0",
    "-0.0",
    "10000000000",
    "1e12",
    "true",
    '"1"',
    "[]",
    "{}",
]
EXPRESSIONS = [
    "(x1+x2+u+1)**100",
    "abs(p)*x1 + u",
    "sqrt(-1)*x1 + u",
    "log(-1) + u",
    "x1/(sin(x1)**2 + cos(x1)**2 - 1) + u",
    "-x1**2 # + u",
    "__import__('os').system('true')",
    "(lambda: 1)()",
    "x1.__class__",
    "+".join(["x1"] * 3300),
    "(" * 300 + "x1" + ")" * 300,
    "2**2**2**2**2",
    "exp(exp(exp(100)))",
    "x1**-1000",
    "atan2(sqrt(-1), 1)",
    "sign(u)",
    "u**2",
    "p*p",
    "x1 if u else x2",
    "\x1b[31mx1",
    "x1\x00",
    "9" * 200,
    "",
    "   ",
    "t",
    "abs(t)",
    "1/t",
]
JUNK = ["\x1b[2J", "\x00", "\ufeff", "#", "[", "{", '"', "'''", "\n", "\\", "]]", "=", "\u202e"]
KEYWORDS = ["lambda", "None", "True", "if", "class", "pi", "sin"]


def mutate(text: str, rng: random.Random) -> str:
    """One to three random edits of ``text`` from the hostile classes above."""
    for _ in range(rng.randint(1, 3)):
        lines = text.split("\n")
        kind = rng.randrange(9)
        i = rng.randrange(len(lines))
        if kind == 0:  # a number becomes a hostile one
            numeric = [j for j, line in enumerate(lines) if "= " in line and line[-1:].isdigit()]
            if numeric:
                j = rng.choice(numeric)
                lines[j] = lines[j].rsplit("= ", 1)[0] + "= " + rng.choice(NUMBERS)
        elif kind == 1:  # an expression string becomes a hostile one
            quoted = [j for j, line in enumerate(lines) if line.count('"') == 2 and "= " in line]
            if quoted:
                j = rng.choice(quoted)
                lines[j] = lines[j].split("= ", 1)[0] + "= " + repr(rng.choice(EXPRESSIONS))
        elif kind == 2:  # junk characters anywhere
            pos = rng.randrange(len(lines[i]) + 1)
            lines[i] = lines[i][:pos] + rng.choice(JUNK) * rng.choice([1, 3, 600]) + lines[i][pos:]
        elif kind == 3:
            del lines[i]
        elif kind == 4:
            lines.insert(i, lines[i])
        elif kind == 5:  # a name becomes a keyword or a function name
            text = "\n".join(lines).replace('"x2"', f'"{rng.choice(KEYWORDS)}"', 1)
            continue
        elif kind == 6:  # deep nesting
            depth = rng.choice([40, 60, 500])
            lines.insert(i, "deep = " + "[" * depth + "]" * depth)
        elif kind == 7:  # truncated
            return "\n".join(lines)[: rng.randrange(len(text) + 1)]
        else:  # a byte-order mark, or an extra table
            lines.insert(0, "\ufeff" if rng.random() < 0.5 else "[domain]\nx1 = '> 0'")
        text = "\n".join(lines)
    return text


class _Hang(Exception):
    pass


@contextlib.contextmanager
def hang_guard(case: str):
    def alarm(signum, frame):
        raise _Hang(case)

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(HANG_GUARD_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_cli(argv: list[str], case: str) -> tuple[int, str]:
    err, out = io.StringIO(), io.StringIO()
    with hang_guard(case), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(argv)
    return code, err.getvalue()


def check_cli(code: int, err: str, case: str) -> None:
    assert code in (0, 2), f"{case}: exit {code}: {err}"
    assert "Traceback" not in err, case
    errors = [line for line in err.splitlines() if line.startswith("adaptrack: error: ")]
    others = [
        line
        for line in err.splitlines()
        if not line.startswith(("adaptrack: error: ", "adaptrack: warning: "))
    ]
    assert not others, f"{case}: {err!r}"
    assert len(errors) == (1 if code == 2 else 0), f"{case}: {err!r}"
    assert all(len(line) <= 2100 and "\x1b" not in line for line in err.splitlines()), case


@pytest.fixture(scope="module")
def rng() -> random.Random:
    return random.Random(SEED)


@pytest.fixture(scope="module", autouse=True)
def memory_guard():
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux
    yield
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    assert after - before < MEMORY_GUARD_BYTES


def test_fuzz_model_files(rng, tmp_path: Path):
    root = resources.files("adaptrack.model").joinpath("plants")
    texts = [root.joinpath(f"{name}.toml").read_text(encoding="utf-8") for name in PLANTS]
    codes = []
    for n in range(N_MODEL):
        case = f"model CASE={n}"
        path = tmp_path / f"m{n}.toml"
        path.write_text(mutate(rng.choice(texts), rng), encoding="utf-8", errors="surrogatepass")
        code, err = run_cli(["analyze", str(path), "--format", "json"], case)
        check_cli(code, err, case)
        codes.append(code)
    # the mutations must mostly hit refusals, but not only (some edits are harmless)
    assert codes.count(2) > N_MODEL // 3 and codes.count(0) > 0


def test_fuzz_scenario_files(rng, tmp_path: Path):
    refused = 0
    for n in range(N_SCENARIO):
        case = f"scenario CASE={n}"
        path = tmp_path / f"s{n}.toml"
        base = rng.choice([SCENARIO, EXPRESSION_SCENARIO])
        path.write_text(mutate(base, rng), encoding="utf-8", errors="surrogatepass")
        try:
            with hang_guard(case):
                load_scenario(path)
        except AdaptrackError as exc:
            message = str(exc)
            assert "\n" not in message and "\x1b" not in message, case
            assert message.startswith(str(path.name)) or message.startswith(str(path)), case
            refused += 1
        except Exception as exc:  # anything else is an internal error
            pytest.fail(f"{case}: {type(exc).__name__}: {exc}")
    assert refused > N_SCENARIO // 3


def test_fuzz_command_lines(rng, tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model = tmp_path / "m.toml"
    root = resources.files("adaptrack.model").joinpath("plants")
    model.write_text(root.joinpath("ex3_8_1.toml").read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "folder").mkdir()
    (tmp_path / "bad.toml").write_text("name = [", encoding="utf-8")
    tokens = [
        "analyze", "run", "compare", "list", "--format", "json", "latex", "pdf", "--out",
        "--quick", "--debug", "--version", "-x", "--", "m.toml", "folder", "bad.toml", "",
        "nope", "ex3_8_1", "\x1b[31m", "a" * 5000, "/dev/null",
    ]  # fmt: skip
    for n in range(N_ARGV):
        case = f"argv CASE={n}"
        argv = [rng.choice(tokens) for _ in range(rng.randint(0, 5))]
        # a command line that would really simulate (run/compare of a valid scenario,
        # reproduce) is not a fuzz case: only bad scenario arguments reach those commands
        if argv[:1] in (["run"], ["compare"]) and "ex3_8_1" in argv:
            argv[argv.index("ex3_8_1")] = "bad.toml"
        if "--debug" in argv or "reproduce" in argv:
            continue  # --debug prints tracebacks on purpose
        code, err = run_cli(argv, case)
        if "--version" in argv and code == 0:
            continue
        check_cli(code, err, case)
        assert model.read_text(encoding="utf-8").startswith('name = "ex3_8_1"'), case
