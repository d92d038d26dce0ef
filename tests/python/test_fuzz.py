"""Bad input into the Python layer (issue 17): wrong types, wrong shapes, NaN and infinite
arrays, huge and tiny numbers, unknown names, into ``RobotModel``, ``pso_minimize``,
``Scenario`` (construction, fields, sections) and ``run``.

The rule, for every case: the call raises ``TypeError``, ``ValueError`` (``mwmr.MwmrError`` and
its subclasses included), ``KeyError``, ``AttributeError`` or (an int too large for a float, as
``math.cos(10**400)``) ``OverflowError``, whose message or note names the argument or field that
was wrong; or it returns, and then every number it returns is finite (a NaN or an
infinity given in is never accepted). Nothing crashes the interpreter and nothing hangs: each
group runs in a child interpreter (``python test_fuzz.py GROUP SEED CASES``) under a timeout, and
the child prints each case before trying it, so a crash names its case. Sizes stay bounded (at
most 10⁵ elements, 10⁵ evaluations). Plain seeded ``random``: a seed gives the same cases.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "scenarios" / "example2.toml"

#: Cases per group in the test run (about 20 s in all on two cores).
CASES = {"model": 5000, "pso": 1000, "scenario": 3000, "run": 200}

NAN, INF = float("nan"), float("inf")
#: Numbers that break arithmetic or sit at the edges of the types.
NUMBERS: list[Any] = [
    NAN, INF, -INF, 1e308, -1e308, 1e-320, 5e-324, 0.0, -0.0, -1.0, 1.5, -1, 0, 1, 2**31,
    2**53 + 1, 2**63, -(2**63) - 1, 2**64, 10**30, 10**400, np.float64(NAN), np.int64(-1), np.float32(1e38),
]
#: Values of the wrong kind.
WRONG: list[Any] = [
    None, True, "x", "", "nan", "1.0", b"1", 1 + 2j, [], {}, (), [1.0], [[1.0]], {"a": 1},
    object(), np.array("x"), np.zeros(0), np.array([1 + 1j]), np.array([None], dtype=object),
]

Failure = tuple[str, str]


def strange(rng: random.Random) -> Any:
    """A number or a value of the wrong kind."""
    return rng.choice(NUMBERS) if rng.random() < 0.6 else rng.choice(WRONG)


def array_of(rng: random.Random, n: int) -> Any:
    """An array-like meant to have ``n`` entries: sometimes right, mostly wrong."""
    k = rng.randrange(9)
    if k == 0:
        return [rng.uniform(-10, 10) for _ in range(n)]
    if k == 1:  # right shape, one strange entry
        a = np.array([rng.uniform(-10, 10) for _ in range(n)])
        a[rng.randrange(n)] = rng.choice([NAN, INF, -INF, 1e308, -1e308, 1e-320])
        return a
    if k == 2:  # wrong length, up to a huge one
        return np.ones(rng.choice([0, 1, n - 1, n + 1, 2 * n, 10**5]))
    if k == 3:  # wrong dimensions
        return np.ones(rng.choice([(n, 1), (1, n), (n, n), (2, n, 1)]))
    if k == 4:  # a list with a wrong element
        items: list[Any] = [1.0] * n
        items[rng.randrange(n)] = rng.choice(WRONG)
        return items
    if k == 5:
        return np.full(n, rng.choice([NAN, INF, 1e308]))
    if k == 6:
        return rng.choice(["abc", b"abcd", {"x": 1}, None, 3.0])
    if k == 7:
        return np.array([1.0] * n, dtype=rng.choice([np.int64, np.float32, np.bool_, object]))
    return strange(rng)


def finite(value: Any) -> bool:
    """Every number in ``value`` (arrays, dicts, lists, objects with ``summary``) is finite."""
    if isinstance(value, (bool, int, str)) or value is None:
        return True
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.isfinite(value).all())
    if isinstance(value, dict):
        return all(finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(finite(v) for v in value)
    return True


def judge(call: Callable[[], Any], names: tuple[str, ...], bad_number: bool) -> Failure | None:
    """Applies the rule (module docs) to one call; ``names`` are what a message may name, and
    ``bad_number`` says that a NaN or an infinity went in (so the call must raise)."""
    import mwmr

    try:
        out = call()
    except (TypeError, ValueError, KeyError, AttributeError, OverflowError) as e:
        # PyO3 names a badly typed argument in a note ("while processing 'theta'"), which the
        # traceback prints under the message.
        message = " ".join([str(e), *getattr(e, "__notes__", [])])
        # A scenario error may name another field the change made inconsistent (a longer
        # sample time, and `duration` is less than one period): it names a field all the same.
        if not any(n in message for n in names) and "field `" not in message:
            return ("unnamed", f"{type(e).__name__}: {message} (expected one of {names})")
        return None
    except mwmr.MwmrError as e:  # a diverged run, say: it must say so clearly
        return None if "robot" in str(e) else ("unnamed", f"{type(e).__name__}: {e}")
    except Exception as e:  # noqa: BLE001 - any other type is a finding
        return ("wrong-type", f"{type(e).__name__}: {e}")
    if bad_number:
        return ("accepted-nan", f"returned {out!r:.200} from a NaN or infinite input")
    summary = getattr(out, "summary", None)
    for part in (out, summary, getattr(out, "poses", None), getattr(out, "x", None)):
        if not finite(part):
            return ("not-finite", f"returned non-finite numbers: {part!r:.300}")
    return None


def has_bad_number(*values: Any) -> bool:
    """A NaN or an infinity anywhere in ``values`` (floats, NumPy arrays, lists)."""
    for v in values:
        if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            return True
        if isinstance(v, np.ndarray) and v.dtype.kind == "f" and not np.isfinite(v).all():
            return True
        if isinstance(v, (list, tuple)) and has_bad_number(*v):
            return True
        if isinstance(v, dict) and has_bad_number(*v.values()):
            return True
    return False


# --- the groups: each case is (description, call, names, bad_number) ----------------------------

PARAMS = ["mass", "sample_time", "wheel_radius", "inertia_z", "inertia_wheel", "half_length",
          "half_width", "viscous_friction", "static_friction_coefficient", "gravity",
          "torque_min", "torque_max"]


def model_case(rng: random.Random) -> tuple[str, Callable[[], Any], tuple[str, ...], bool]:
    import mwmr

    model = mwmr.RobotModel()
    k = rng.randrange(10)
    if k == 0:
        key = rng.choice(PARAMS + ["unknown", "Mass", ""])
        params: Any = {key: strange(rng)} if rng.random() < 0.8 else strange(rng)
        return (f"RobotModel({params!r:.80})", lambda: mwmr.RobotModel(params),
                (key, "params", "robot parameters"), has_bad_number(params))
    state, torque = array_of(rng, 7), array_of(rng, 4)
    theta = rng.uniform(-3, 3) if rng.random() < 0.5 else strange(rng)
    if k == 1:
        return (f"derivative({state!r:.60}, {torque!r:.60})",
                lambda: model.derivative(state, torque), ("state", "torque"),
                has_bad_number(state, torque))
    if k == 2:
        dt = rng.choice([None, 0.01]) if rng.random() < 0.5 else strange(rng)
        integrator = "semi_implicit_euler" if rng.random() < 0.7 else strange(rng)
        return (f"step({state!r:.60}, {torque!r:.60}, {dt!r}, integrator={integrator!r})",
                lambda: model.step(state, torque, dt, integrator=integrator),
                ("state", "torque", "dt", "integrator"), has_bad_number(state, torque, dt))
    if k == 3:
        return (f"body_velocity({torque!r:.60})", lambda: model.body_velocity(torque),
                ("q_dot",), has_bad_number(torque))
    if k == 4:
        return (f"world_velocity({theta!r}, {torque!r:.60})",
                lambda: model.world_velocity(theta, torque), ("theta", "q_dot"),
                has_bad_number(theta, torque))
    v = array_of(rng, 3)
    if k == 5:
        return (f"wheel_speeds_for_body_velocity({v!r:.60})",
                lambda: model.wheel_speeds_for_body_velocity(v), ("velocity",),
                has_bad_number(v))
    if k == 6:
        return (f"wheel_speeds_for_world_velocity({theta!r}, {v!r:.60})",
                lambda: model.wheel_speeds_for_world_velocity(theta, v), ("theta", "velocity"),
                has_bad_number(theta, v))
    q = array_of(rng, 4)
    if k == 7:
        return (f"wheel_accelerations({q!r:.60}, {torque!r:.60})",
                lambda: model.wheel_accelerations(q, torque), ("q_dot", "torque"),
                has_bad_number(q, torque))
    if k == 8:
        return (f"saturate({torque!r:.60})", lambda: model.saturate(torque), ("torque",),
                has_bad_number(torque))
    return (f"kinetic_energy({state!r:.60})", lambda: model.kinetic_energy(state), ("state",),
            has_bad_number(state))


PSO_OPTIONS = ["w_max", "w_min", "c1", "c2", "velocity_limit", "gbest_update",
               "random_coefficients", "parallel", "unknown"]


def pso_case(rng: random.Random) -> tuple[str, Callable[[], Any], tuple[str, ...], bool]:
    import mwmr

    dim = rng.choice([1, 2, 3])
    lower: Any = [-1.0] * dim
    upper: Any = [1.0] * dim
    kwargs: dict[str, Any] = {"particles": 5, "iterations": 3}
    fun: Any = lambda x: float(np.sum(np.asarray(x) ** 2))  # noqa: E731
    names: tuple[str, ...]
    k = rng.randrange(7)
    if k == 0:
        lower = array_of(rng, dim)
        names = ("lower", "upper")
    elif k == 1:
        upper = array_of(rng, dim)
        names = ("lower", "upper")
    elif k == 2:
        name = rng.choice(["particles", "iterations", "seed"])
        # Large but valid sizes only with a small other budget: 10⁵ evaluations at most.
        kwargs[name] = rng.choice([10**5, 10**6 + 1, 10**12]) if rng.random() < 0.2 else strange(rng)
        if name != "seed":
            kwargs["iterations" if name == "particles" else "particles"] = 1
        names = (name,)
    elif k == 3:
        kwargs["x0"] = array_of(rng, dim) if rng.random() < 0.7 else np.ones((2, 2, dim))
        names = ("x0", "warm start", "warm_starts")
    elif k == 4:
        name = rng.choice(PSO_OPTIONS)
        kwargs[name] = strange(rng) if rng.random() < 0.8 else rng.choice(["sequential", "x"])
        names = (name,)
    elif k == 5:
        fun = rng.choice([None, 3, "f", lambda x: "x", lambda x: None, lambda x: [1.0, 2.0],
                          lambda x: NAN, lambda x: 1e308, lambda: 1.0])
        names = ("fun", "float", "real number", "argument")
    else:
        kwargs["batch"] = True
        fun = rng.choice([lambda x: np.zeros(len(x) + 1), lambda x: "x", lambda x: np.full(len(x), NAN),
                          lambda x: np.zeros((len(x), 2)), lambda x: np.sum(x ** 2, axis=1)])
        names = ("batch", "fun")
    description = f"pso_minimize(lower={lower!r:.60}, upper={upper!r:.60}, {kwargs!r:.200})"

    def call() -> Any:
        result = mwmr.pso_minimize(fun, lower, upper, **kwargs)
        # A cost NaN for every particle is reported as such, not as a best point.
        return result.x if result.status == "max_iterations" else None

    bad = has_bad_number(lower, upper, kwargs.get("x0"), *[v for v in kwargs.values()])
    return (description, call, names, bad)


def scenario_paths(tree: Any, prefix: str = "") -> list[str]:
    """Every dotted path of a scenario's dict (the paths ``Scenario.set`` takes)."""
    out = []
    if isinstance(tree, dict):
        for k, v in tree.items():
            p = f"{prefix}.{k}" if prefix else k
            out.append(p)
            out.extend(scenario_paths(v, p))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            p = f"{prefix}[{i}]"
            out.append(p)
            out.extend(scenario_paths(v, p))
    return out


_BASE: dict[str, Any] = {}


def base() -> Any:
    import mwmr

    if not _BASE:
        s = mwmr.Scenario.load(EXAMPLE)
        s.duration = 0.1  # four steps: the run group stays quick
        _BASE["scenario"] = s
        _BASE["paths"] = scenario_paths(s.to_dict())
    return _BASE["scenario"].copy()


def mutate(rng: random.Random, s: Any) -> tuple[str, Callable[[], Any], tuple[str, ...], bool]:
    """One change to ``s``: a field set by path, a section attribute, a property, a dict."""
    import mwmr

    path = rng.choice(_BASE["paths"] + ["unknown", "pso.unknown", "robots[99].id", "robots[x]",
                                        "", "..", "dmpc.q[7]"])
    value = strange(rng) if rng.random() < 0.8 else array_of(rng, rng.choice([2, 3, 4]))
    last = path.split(".")[-1].split("[")[0] or path
    # A value inside a tagged table (`reference`, `obstacles[k]`) is named by that table.
    names = (path, last, path.split(".")[0], "path", "setting")
    bad = has_bad_number(value)
    k = rng.randrange(5)
    if k == 0:
        return (f"set({path!r}, {value!r:.80})", lambda: s.set(path, value), names, bad)
    if k == 1:
        section = rng.choice(["pso", "sqp", "pid", "dmpc", "robot", "plant", "network", "compensator"])
        key = rng.choice(list(s.to_dict().get(section, {"x": 0})) + ["unknown"])
        return (f"{section}.{key} = {value!r:.80}", lambda: setattr(getattr(s, section), key, value),
                (f"{section}.{key}", key), bad)
    if k == 2:
        prop = rng.choice(["duration", "seed", "name", "preset", "controller"])
        return (f"{prop} = {value!r:.80}", lambda: setattr(s, prop, value), (prop,), bad)
    if k == 3:
        tree = s.to_dict()
        parent, key = tree, None
        for part in rng.choice(_BASE["paths"]).replace("[", ".[").split("."):
            if key is not None:
                parent = parent[key]
            key = int(part[1:-1]) if part.startswith("[") else part
        parent[key] = value  # type: ignore[index]
        return (f"from_dict(... {key!r} = {value!r:.80})", lambda: mwmr.Scenario.from_dict(tree),
                (str(key), "field", "data"), bad)
    text = s.to_toml()
    i = rng.randrange(len(text))
    text = text[:i] + rng.choice(["nan", "inf", "[", "]", "=", '"', "\n", "1e308", "-"]) + text[i + 1:]
    return (f"from_toml(... {text[max(0, i - 20):i + 20]!r} ...)",
            lambda: mwmr.Scenario.from_toml(text, "fuzz.toml"), ("fuzz.toml",), False)


def scenario_case(rng: random.Random) -> tuple[str, Callable[[], Any], tuple[str, ...], bool]:
    s = base()
    description, change, names, bad = mutate(rng, s)

    def call() -> Any:
        out = change()
        # Accepted: the scenario still validates and writes itself back.
        s.validate()
        s.to_toml()
        return out

    return (description, call, names, bad)


def run_case(rng: random.Random) -> tuple[str, Callable[[], Any], tuple[str, ...], bool]:
    import mwmr

    s = base()
    description, change, _, _ = mutate(rng, s)
    try:
        change()
    except Exception:  # noqa: BLE001 - rejected changes are the scenario group's business
        pass
    s.duration = min(s.duration, 0.1)
    controller = rng.choice(["pso", "sqp", "pid"]) if rng.random() < 0.7 else strange(rng)
    seed = rng.choice([None, 1]) if rng.random() < 0.7 else strange(rng)
    return (f"run({description}, controller={controller!r}, seed={seed!r})",
            lambda: mwmr.run(s, controller=controller, seed=seed), ("controller", "seed"),
            has_bad_number(seed))


GROUPS = {"model": model_case, "pso": pso_case, "scenario": scenario_case, "run": run_case}


def child(group: str, seed: int, cases: int) -> None:
    """Runs ``cases`` cases of ``group``; prints each case, then the findings as JSON."""
    import warnings

    warnings.simplefilter("ignore")  # NumPy's own warnings on strange dtypes are not findings
    rng = random.Random(seed)
    findings = []
    for n in range(cases):
        description, call, names, bad = GROUPS[group](rng)
        print(f"case {n}: {description}", flush=True)
        failure = judge(call, names, bad)
        if failure is not None:
            findings.append({"case": n, "call": description, "kind": failure[0],
                             "message": failure[1]})
    print("RESULT " + json.dumps({"cases": cases, "findings": findings}), flush=True)


@pytest.mark.parametrize("group", sorted(GROUPS))
def test_bad_input_raises_a_named_error_and_never_crashes(group: str) -> None:
    cases = int(os.environ.get("MWMR_PY_FUZZ_CASES", CASES[group]))
    done = subprocess.run(
        [sys.executable, __file__, group, "1", str(cases)],
        capture_output=True, text=True, timeout=600,
    )
    lines = done.stdout.splitlines()
    last = lines[-1] if lines else ""
    assert done.returncode == 0 and last.startswith("RESULT "), (
        f"the child interpreter died (status {done.returncode}) at {last[:500]}\n"
        f"{done.stderr[-2000:]}"
    )
    result = json.loads(last[len("RESULT "):])
    assert result["cases"] == cases
    shown = "\n".join(f"{f['kind']}: {f['call']}\n    {f['message']}" for f in result["findings"][:10])
    assert not result["findings"], f"{len(result['findings'])} findings:\n{shown}"


def test_what_the_fuzzer_found_stays_fixed() -> None:
    """The findings of this harness (docs/testing.md), one call each."""
    import mwmr

    model = mwmr.RobotModel()
    with pytest.raises(mwmr.ModelError, match=r"`state\[3\]` must be a finite number"):
        model.derivative([0.0, 0.0, 0.0, NAN, 0.0, 0.0, 0.0], [0.0] * 4)
    with pytest.raises(mwmr.ModelError, match="`torque"):
        model.saturate([INF, 0.0, 0.0, 0.0])
    with pytest.raises(mwmr.ModelError, match="`theta`"):
        model.world_velocity(NAN, [1.0] * 4)
    with pytest.raises(mwmr.ModelError, match="not finite"):
        model.wheel_speeds_for_body_velocity([1e308, 1e308, 1e308])
    fun = lambda x: float(np.sum(x**2))  # noqa: E731
    with pytest.raises(mwmr.PsoError, match="`particles`"):
        mwmr.pso_minimize(fun, [-1.0], [1.0], particles=-1)
    with pytest.raises(mwmr.PsoError, match="`w_min`"):
        mwmr.pso_minimize(fun, [-1.0], [1.0], w_min="sequential")
    with pytest.raises(mwmr.PsoError, match="`x0`"):
        mwmr.pso_minimize(fun, [-1.0], [1.0], x0=[INF])
    s = mwmr.Scenario.load(EXAMPLE)
    with pytest.raises((TypeError, ValueError), match="duration"):
        s.set("duration", np.array("x"))


if __name__ == "__main__":
    child(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
