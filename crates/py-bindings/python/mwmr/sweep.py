"""Parameter sweeps: one run per combination of controller, seed and grid values, serially or on
any ``concurrent.futures``-style executor (a ``ProcessPoolExecutor``, a
``dask.distributed.Client``, Ray's ``concurrent.futures`` pool).

Each run travels as plain data, the scenario as TOML text plus its changes, and is
deterministic, so every executor gives the records a serial sweep gives (all but the timing
fields ``solve_time_us`` and ``wall_time_s``).

>>> import mwmr
>>> s = mwmr.Scenario.load("scenarios/example1.toml")                 # doctest: +SKIP
>>> result = mwmr.sweep(s, seeds=range(4), grid={"pso.particles": [50, 100]})  # doctest: +SKIP
>>> result.to_pandas().groupby("pso.particles")["rms.x"].mean()      # doctest: +SKIP
"""

from __future__ import annotations

import concurrent.futures
import importlib
import itertools
import queue
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any, Callable, Optional, Protocol, Union, overload

from mwmr._mwmr import Scenario, ScenarioError, _check_seed, run
from mwmr._progress import Progress

__all__ = ["Executor", "SweepResult", "sweep"]

#: Largest seed: seeds are unsigned 64-bit integers, as on the command line.
_SEED_MAX = 2**64 - 1

Record = dict[str, Any]


class _Future(Protocol):
    def result(self) -> Any: ...


class Executor(Protocol):
    """Anything with ``submit(fn, *args)`` returning a future with ``result()``
    (``concurrent.futures.Executor``, ``dask.distributed.Client``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> Any: ...


def _run_task(
    toml: str, controller: str, seed: int, changes: Mapping[str, Any]
) -> Record:
    """One run of a sweep, as a worker executes it: plain data in, a plain dict out. A failure
    is the record's ``error``, never an exception."""
    record: Record = {"controller": controller, "seed": seed, **changes}
    try:
        scenario = Scenario.from_toml(toml, "<sweep>")
        if changes:
            scenario.update(dict(changes))
        summary = run(scenario, controller, seed).summary
    except Exception as e:  # noqa: BLE001 - every failure is reported in its record
        record["error"] = f"{type(e).__name__}: {e}"
        return record
    record.update(summary)
    record.update(changes)
    record["error"] = None
    return record


class SweepResult(Sequence[Record]):
    """The records of a sweep, one per run in the order of the Cartesian product (controller,
    then seed, then the grid values in the order of ``grid``'s keys).

    A record holds the run's summary (the keys of ``mwmr-sim run --json``), ``controller``,
    ``seed``, the swept values under their dotted paths, and ``error``: ``None``, or the
    message of a run that failed (which then has no summary keys).
    """

    def __init__(self, records: list[Record], grid: Mapping[str, Sequence[Any]]) -> None:
        self._records = records
        self.grid: dict[str, list[Any]] = {k: list(v) for k, v in grid.items()}

    @overload
    def __getitem__(self, index: int) -> Record: ...
    @overload
    def __getitem__(self, index: slice) -> list[Record]: ...
    def __getitem__(self, index: Union[int, slice]) -> Union[Record, list[Record]]:
        return self._records[index]

    def __len__(self) -> int:
        return len(self._records)

    def __iter__(self) -> Iterator[Record]:
        return iter(self._records)

    @property
    def records(self) -> list[Record]:
        """The records (a list of dicts)."""
        return list(self._records)

    @property
    def failures(self) -> list[Record]:
        """The records of the runs that failed."""
        return [r for r in self._records if r.get("error") is not None]

    def to_pandas(self) -> Any:
        """The records as a ``pandas.DataFrame``, one row per run; nested summary values become
        dotted columns (``rms.x``, ``consensus_error.mean``). Needs pandas."""
        try:
            # Imported by name: pandas is optional and its stubs are a separate package.
            pd = importlib.import_module("pandas")
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("SweepResult.to_pandas needs pandas: pip install pandas") from e
        rows = [_flatten(r) for r in self._records]
        return pd.DataFrame(rows)

    def __repr__(self) -> str:
        return (
            f"SweepResult({len(self._records)} runs, {len(self.failures)} failed, "
            f"grid={list(self.grid)})"
        )


def _flatten(record: Mapping[str, Any], prefix: str = "") -> Record:
    out: Record = {}
    for k, v in record.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _seeds(seeds: Union[int, Iterable[int]], first: int) -> list[int]:
    if isinstance(seeds, int):
        n = _check_seed(seeds, "seeds")
        out = [(first + k) % (_SEED_MAX + 1) for k in range(n)]
    else:
        out = [_check_seed(s, "seeds") for s in seeds]
    if not out:
        raise ScenarioError("`seeds` is empty: expected at least one seed")
    return out


def _check_grid(scenario: Scenario, grid: Mapping[str, Sequence[Any]]) -> dict[str, list[Any]]:
    """The grid as lists; a key that names no setting is a ``ValueError`` naming it."""
    out: dict[str, list[Any]] = {}
    for key, values in grid.items():
        if not isinstance(key, str):
            raise TypeError(f"grid keys are dotted setting paths, found {key!r}")
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise TypeError(f"grid[{key!r}] must be a list of values, found {values!r}")
        values = list(values)
        if not values:
            raise ValueError(f"grid[{key!r}] is empty: expected at least one value")
        # A setting absent from the tree (an optional one left unset) is still a setting: set
        # it and see whether the scenario knows the field.
        probe = scenario.copy()
        try:
            probe.set(key, values[0])
        except KeyError as e:
            raise ValueError(f"grid key {key!r}: {e.args[0] if e.args else e}") from None
        except ScenarioError as e:
            if "unknown field" in str(e) or "invalid setting path" in str(e):
                raise ValueError(f"grid key {key!r} is not a scenario setting: {e}") from None
            # A known setting whose value is rejected fails in its runs, reported per run.
        except (TypeError, ValueError):
            pass
        out[key] = values
    return out


def _check_executor(executor: object) -> None:
    """Rejects a process pool that forks: the child inherits the parent's thread pool (rayon's,
    which runs the robots in parallel) without its threads, and its first run waits forever."""
    if isinstance(executor, concurrent.futures.ProcessPoolExecutor):
        context = getattr(executor, "_mp_context", None)
        if context is not None and context.get_start_method() == "fork":
            raise ValueError(
                "executor: a ProcessPoolExecutor that forks its workers would hang (a forked "
                "worker has the parent's thread pool without its threads); make it with "
                "mp_context=multiprocessing.get_context('spawn') or 'forkserver'"
            )
    if not callable(getattr(executor, "submit", None)):
        raise TypeError(
            f"executor must have a submit(fn, *args) method, found {type(executor).__name__}"
        )


def sweep(
    scenario: Union[Scenario, str, Any],
    controllers: Union[str, Iterable[str]] = ("pso",),
    seeds: Union[int, Iterable[int]] = 5,
    grid: Optional[Mapping[str, Sequence[Any]]] = None,
    *,
    executor: Optional[Executor] = None,
    progress: Union[bool, Callable[[int, int], object]] = True,
) -> SweepResult:
    """Runs every combination of ``controllers`` × ``seeds`` × the ``grid`` values.

    ``scenario`` is a :class:`Scenario` or the path of a scenario file. ``seeds`` is a count
    ``n`` (the scenario's seed and the next ``n - 1``, as ``mwmr.compare``) or an iterable of
    seeds. ``grid`` maps dotted setting paths (as :meth:`Scenario.set` takes them:
    ``"pso.particles"``, ``"dmpc.horizon"``, ``"robots[0].position"``) to lists of values; a
    path that names no setting raises ``ValueError`` naming it. ``executor`` is anything with
    ``submit(fn, *args)`` returning a future with ``result()``: ``None`` runs serially here, a
    ``concurrent.futures.ProcessPoolExecutor`` (with a ``"spawn"`` or ``"forkserver"``
    context: a forking pool is refused, its workers would hang) or a
    ``dask.distributed.Client`` spreads the runs.
    ``progress=True`` shows a bar of the runs done (tqdm's when installed); a callable gets
    ``(done, total)``.

    A run that fails (a combination the scenario rejects, an error in a worker) is a record with
    its ``error``; the other runs are kept. Returns a :class:`SweepResult`.
    """
    if executor is not None:
        _check_executor(executor)
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    kinds = [controllers] if isinstance(controllers, str) else list(controllers)
    if not kinds:
        raise ScenarioError("`controllers` is empty: expected at least one of pso, sqp, pid")
    for c in kinds:
        if c not in ("pso", "sqp", "pid"):
            # The command line's message (mwmr_dmpc's ControllerKind).
            raise ScenarioError(f"unknown controller `{c}`: expected one of pso, sqp, pid")
    seed_list = _seeds(seeds, scenario.seed)
    checked = _check_grid(scenario, grid or {})
    toml = scenario.to_toml()
    keys = list(checked)
    tasks = [
        (c, s, dict(zip(keys, values)))
        for c, s, values in itertools.product(
            kinds, seed_list, itertools.product(*checked.values())
        )
    ]
    total = len(tasks)
    bar: Optional[Callable[[int, int], object]]
    own_bar: Optional[Progress] = None
    if progress is True:
        own_bar = Progress("runs")
        bar = own_bar
    elif progress is False or progress is None:
        bar = None
    elif callable(progress):
        bar = progress
    else:
        raise TypeError(f"`progress` must be True, False or a callable, found {progress!r}")

    records: list[Optional[Record]] = [None] * total
    failed = 0

    def report(done: int) -> None:
        if bar is not None:
            bar(done, total)
        if own_bar is not None and failed:
            own_bar.set_postfix(f"{failed} failed")

    try:
        if bar is not None:
            bar(0, total)
        if executor is None:
            for n, (c, s, changes) in enumerate(tasks):
                records[n] = _run_task(toml, c, s, changes)
                failed += records[n]["error"] is not None  # type: ignore[index]
                report(n + 1)
        else:
            futures = [executor.submit(_run_task, toml, c, s, changes) for c, s, changes in tasks]
            for done, n in enumerate(_as_completed(futures), start=1):
                c, s, changes = tasks[n]
                try:
                    records[n] = futures[n].result()
                except Exception as e:  # noqa: BLE001 - a lost worker, a pickling error
                    records[n] = {
                        "controller": c,
                        "seed": s,
                        **changes,
                        "error": f"{type(e).__name__}: {e}",
                    }
                failed += records[n]["error"] is not None  # type: ignore[index]
                report(done)
    finally:
        if own_bar is not None:
            own_bar.close()
    return SweepResult([r for r in records if r is not None], checked)


def _as_completed(futures: list[Any]) -> Iterator[int]:
    """Indices of ``futures`` as they finish: through ``add_done_callback`` when the futures
    have it (``concurrent.futures``, dask), else in submission order."""
    if not all(hasattr(f, "add_done_callback") for f in futures):
        yield from range(len(futures))
        return
    finished: queue.Queue[int] = queue.Queue()
    for n, f in enumerate(futures):
        f.add_done_callback(lambda _f, n=n: finished.put(n))
    for _ in futures:
        yield finished.get()
