"""Sweep cases, parameters and the results store, without running the harness."""

from __future__ import annotations

import json

import pytest
from twokpi.core.plugins import VELOCITY_LOOPS, names
from twokpi.sweep.cases import DRAWN, MonteCarloRanges, grid_cases, monte_carlo_cases
from twokpi.sweep.params import (
    PARAMETERS,
    ParameterError,
    defaults,
    format_value,
    parse_set,
    parse_vary,
)
from twokpi.sweep.store import ResultStore, StoreError


def test_monte_carlo_case_ids_and_draws_do_not_depend_on_the_number_of_runs():
    few = monte_carlo_cases(5, 3, MonteCarloRanges())
    many = monte_carlo_cases(12, 3, MonteCarloRanges())
    assert many[:5] == few
    assert [c["id"] for c in many[9:]] == ["mc009", "mc010", "mc011"]
    assert monte_carlo_cases(5, 4, MonteCarloRanges()) != few


def test_monte_carlo_draws_stay_in_their_ranges():
    r = MonteCarloRanges(mass_error=0.2, friction=0.05, noise=1.0, latency=3, tilt=10)
    for c in monte_carlo_cases(40, 1, r):
        p = c["params"]
        assert all(0.8 <= f <= 1.2 for f in p["mass_links"] + p["inertia_links"])
        assert p["mass"] == pytest.approx(sum(p["mass_links"]) / len(p["mass_links"]))
        assert 0 <= p["friction"] <= 0.05 and 0 <= p["noise_counts"] <= 1.0
        assert p["latency_ms"] in (0.0, 1.0, 2.0, 3.0) and 0 <= p["tilt_deg"] <= 10
        assert set(PARAMETERS) <= set(p)


def test_setting_a_drawn_parameter_fixes_it_and_leaves_the_other_draws():
    free = monte_carlo_cases(6, 9, MonteCarloRanges())
    fixed = monte_carlo_cases(6, 9, MonteCarloRanges(), {"mass": 1.2, "loop_tau": 0.033})
    for a, b in zip(free, fixed):
        assert b["params"]["mass"] == 1.2 and b["params"]["mass_links"] == [1.2] * 3
        assert b["params"]["loop_tau"] == 0.033
        for name in set(DRAWN) - {"mass"}:
            assert a["params"][name] == b["params"][name]


def test_grid_is_the_full_product_named_by_its_varied_values():
    loops = names(VELOCITY_LOOPS)
    cases = grid_cases({"loop_tau": [0.066, 0.033], "velocity_loop": loops,
                        "mass": [0.9, 1.0, 1.1]}, {"hold": 1.5})
    assert len(cases) == 2 * len(loops) * 3
    assert len({c["id"] for c in cases}) == len(cases)
    first = cases[0]
    assert first["id"] == f"loop_tau=0.066,velocity_loop={loops[0]},mass=0.9"
    assert first["params"] == {**defaults(), "hold": 1.5, "loop_tau": 0.066, "mass": 0.9,
                               "velocity_loop": loops[0]}


def test_ids_keep_values_exact():
    assert format_value(0.033) == "0.033" and format_value(2.0) == "2"
    assert float(format_value(1 / 3)) == 1 / 3  # not "0.333333"
    assert format_value(1.0000001) != format_value(1.0000002)


def test_parameters_are_checked():
    assert parse_set(["mass=1.2", "velocity_loop=paper", "seed=5"]) == {
        "mass": 1.2, "velocity_loop": "paper", "seed": 5}
    assert parse_vary(["sigma1=0.1,0.15"]) == {"sigma1": [0.1, 0.15]}
    for bad in (["wind=1"], ["mass=0"], ["mass=nan"], ["seed=1.5"], ["mass"], ["mass="],
                ["mass=1", "mass=2"], [f"velocity_loop={'x' * 9}"]):
        with pytest.raises(ParameterError):
            parse_set(bad)
    with pytest.raises(ParameterError):
        parse_vary(["mass=1,1"])
    with pytest.raises(ValueError):
        MonteCarloRanges(mass_error=1.0).check()


def test_laws_are_the_names_the_nodes_take():
    """Any name the plug-in groups know, or module:Class; a bad one before any case runs."""
    assert parse_set(["velocity_loop=robust", "pendulum_law=paper"]) == {
        "velocity_loop": "robust", "pendulum_law": "paper"}
    mine = "twokpi.core.pendulum_control:PendulumController"
    assert parse_vary([f"pendulum_law=paper,{mine}"]) == {"pendulum_law": ["paper", mine]}
    with pytest.raises(ParameterError, match="pendulum_law=pid: unknown pendulum law 'pid'"):
        parse_set(["pendulum_law=pid"])
    with pytest.raises(ParameterError, match="has no method torque"):
        parse_set([f"velocity_loop={mine}"])


def _result(ok: bool) -> dict:
    return {"figures": {"success": ok, "max_angle_hold_deg": 1.0}, "wall_s": 0.1}


def test_store_resumes_with_the_missing_cases_only(tmp_path):
    out = tmp_path / "s.json"
    cases = grid_cases({"mass": [0.9, 1.0, 1.1]})
    with ResultStore(out) as store:
        assert store.missing(cases) == cases
        store.add(cases[0], _result(True))
        store.add(cases[2], _result(False))
    with ResultStore(out) as store:
        assert store.missing(cases) == [cases[1]]
        assert store.records[cases[2]["id"]]["figures"]["success"] is False
        # another sweep in the same file is refused, not mixed
        with pytest.raises(StoreError, match="other loop_tau"):
            store.missing(grid_cases({"mass": [0.9]}, {"loop_tau": 0.05}))


def test_store_drops_a_line_cut_short_and_appends_after_it(tmp_path):
    out = tmp_path / "s.json"
    cases = grid_cases({"mass": [0.9, 1.0]})
    with ResultStore(out) as store:
        store.add(cases[0], _result(True))
    log = out.with_suffix(".jsonl")
    log.write_text(log.read_text() + '{"id": "mass=1", "par')  # killed mid-write
    with ResultStore(out) as store:
        assert store.missing(cases) == [cases[1]]
        store.add(cases[1], _result(True))
    assert [json.loads(x)["id"] for x in log.read_text().splitlines()] == ["mass=0.9", "mass=1"]


def test_store_is_locked_while_a_sweep_writes_it(tmp_path):
    with ResultStore(tmp_path / "s.json") as store:
        store.add(grid_cases({"mass": [1.0]})[0], _result(True))
        with pytest.raises(StoreError, match="another sweep"):
            ResultStore(tmp_path / "s.json").__enter__()


def test_final_document_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "s.json"
    out.write_text("old")
    with ResultStore(out) as store:
        store.write_final({"cases": {}})
    assert json.loads(out.read_text()) == {"cases": {}}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]  # no temporary, no empty log
