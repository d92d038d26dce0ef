"""Sweeps: the Cartesian product of controllers, seeds and grid values, one record per run equal
to that run's own summary; the same records on a real multi-process dask cluster and a process
pool as serially; failures recorded per run; unknown grid keys rejected by name."""

from __future__ import annotations

import concurrent.futures
import io
import multiprocessing
from typing import Any

import pytest
from conftest import EXAMPLES, without_timing

import mwmr
from mwmr._progress import Progress

SHORT = 0.5  # s: 20 steps


def short() -> mwmr.Scenario:
    s = mwmr.Scenario.load(EXAMPLES[0])
    s.duration = SHORT
    return s


def comparable(records: Any) -> list[dict[str, Any]]:
    return [without_timing(dict(r)) for r in records]


def test_one_record_per_combination_equal_to_its_run() -> None:
    s = short()
    result = mwmr.sweep(
        s,
        controllers=("pid", "pso"),
        seeds=[3, 4],
        grid={"pso.particles": [10, 20], "dmpc.horizon": [3]},
        progress=False,
    )
    assert len(result) == 2 * 2 * 2 * 1
    combos = [(r["controller"], r["seed"], r["pso.particles"], r["dmpc.horizon"]) for r in result]
    assert combos == [
        (c, seed, p, 3) for c in ("pid", "pso") for seed in (3, 4) for p in (10, 20)
    ]
    assert result.failures == []
    for r in result:
        changed = s.copy()
        changed.update({"pso.particles": r["pso.particles"], "dmpc.horizon": 3})
        expected = mwmr.run(changed, r["controller"], r["seed"]).summary
        assert without_timing({k: r[k] for k in expected}) == without_timing(expected)
        assert r["error"] is None
    # The swept setting reaches the run: PSO results differ with the swarm size.
    pso = [r for r in result if r["controller"] == "pso" and r["seed"] == 3]
    assert pso[0]["rms"] != pso[1]["rms"]


def test_a_dask_cluster_gives_the_serial_records() -> None:
    distributed = pytest.importorskip("dask.distributed")
    s = short()
    kwargs: dict[str, Any] = dict(
        controllers="pso", seeds=[1, 2], grid={"pso.particles": [10, 20]}, progress=False
    )
    serial = mwmr.sweep(s, **kwargs)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        pids = set(client.run(lambda: __import__("os").getpid()).values())
        assert len(pids) == 2  # two worker processes
        on_dask = mwmr.sweep(s, executor=client, **kwargs)
    assert comparable(on_dask) == comparable(serial)


def test_a_process_pool_gives_the_serial_records() -> None:
    s = short()
    kwargs: dict[str, Any] = dict(controllers="pid", seeds=2, progress=False)
    serial = mwmr.sweep(s, **kwargs)
    spawn = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=spawn) as pool:
        pooled = mwmr.sweep(s, executor=pool, **kwargs)
    assert comparable(pooled) == comparable(serial)
    assert [r["seed"] for r in serial] == [s.seed, s.seed + 1]


def test_a_forking_process_pool_is_refused_before_it_hangs() -> None:
    fork = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=fork) as pool:
        with pytest.raises(ValueError, match="spawn"):
            mwmr.sweep(short(), executor=pool, progress=False)
    with pytest.raises(TypeError, match="submit"):
        mwmr.sweep(short(), executor=object(), progress=False)  # type: ignore[arg-type]


def test_a_failing_run_is_a_record_and_the_others_are_kept() -> None:
    # 0 particles is rejected by the scenario's validation, 10 runs.
    result = mwmr.sweep(short(), controllers="pso", seeds=[1], grid={"pso.particles": [0, 10]},
                        progress=False)
    bad, good = result
    assert bad["pso.particles"] == 0 and "pso.particles" in bad["error"]
    assert "rms" not in bad
    assert good["error"] is None and good["rms"]["x"] >= 0
    assert result.failures == [bad]


@pytest.mark.parametrize("key", ["pso.particle", "no_such_section.x", "robots[9].id", "a..b"])
def test_an_unknown_grid_key_is_a_value_error_naming_it(key: str) -> None:
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace(".", r"\.")):
        mwmr.sweep(short(), grid={key: [1]}, progress=False)


def test_an_unset_optional_setting_can_be_swept() -> None:
    s = mwmr.Scenario.generate(robots=4, duration=SHORT)
    with pytest.raises(KeyError):
        s.get("paper_table")  # optional and unset: not in the scenario's tree
    result = mwmr.sweep(s, controllers="pid", seeds=[1], grid={"paper_table": [7]}, progress=False)
    assert result[0]["error"] is None and result[0]["paper_table"] == 7


def test_to_pandas_has_a_row_per_run_and_dotted_columns() -> None:
    pytest.importorskip("pandas")
    result = mwmr.sweep(short(), controllers="pid", seeds=3, progress=False)
    df = result.to_pandas()
    assert len(df) == 3
    assert list(df["seed"]) == [r["seed"] for r in result]
    assert list(df["rms.x"]) == [r["rms"]["x"] for r in result]


def test_progress_counts_the_runs() -> None:
    seen: list[tuple[int, int]] = []
    mwmr.sweep(short(), controllers="pid", seeds=2, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(0, 2), (1, 2), (2, 2)]


def test_the_text_bar_draws_its_counts() -> None:
    out = io.StringIO()
    bar = Progress("runs", file=out)
    bar(0, 4)
    bar(4, 4)
    bar.close()
    last = out.getvalue().rstrip("\n").split("\r")[-1]
    assert "4/4 runs" in last and "100%" in last and "#" * 30 in last


def test_run_with_progress_true_draws_a_bar_and_changes_nothing(
    capsys: pytest.CaptureFixture[str],
) -> None:
    s = short()
    plain = mwmr.run(s, controller="pid", seed=1)
    with_bar = mwmr.run(s, controller="pid", seed=1, progress=True)
    assert without_timing(with_bar.summary) == without_timing(plain.summary)
    err = capsys.readouterr().err
    assert f"{s.steps}/{s.steps}" in err


def test_compare_with_progress_true_draws_a_bar(capsys: pytest.CaptureFixture[str]) -> None:
    s = short()
    mwmr.compare(s, controllers="pid", seeds=1, progress=True)
    assert f"{s.steps}/{s.steps}" in capsys.readouterr().err


@pytest.mark.parametrize("seed", [-1, 2**64])
def test_a_seed_out_of_range_is_a_value_error_with_the_cli_message(seed: int) -> None:
    with pytest.raises(ValueError, match=f"invalid value '{seed}' for 'seed'"):
        mwmr.run(short(), seed=seed)
    with pytest.raises(ValueError, match=f"invalid value '{seed}' for 'seeds'"):
        mwmr.compare(short(), controllers="pid", seeds=[seed])
    with pytest.raises(ValueError, match=f"invalid value '{seed}' for 'seeds'"):
        mwmr.sweep(short(), seeds=[seed], progress=False)
