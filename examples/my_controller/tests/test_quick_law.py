"""The "quick" pendulum law in twokpi's graph and harness: the tests a user writes for a
law of their own, with twokpi's pytest plugin (its fixtures `swing` and `twokpi_graph`
come with twokpi: nothing to import)."""

from __future__ import annotations

from my_controller.law import QuickPendulumLaw

QUICK = {"pendulum_controller": {"law": "quick"}}


def test_the_quick_law_swings_up_and_holds_upright_in_one_process(swing, twokpi_graph):
    graph = twokpi_graph(QUICK)
    assert type(graph.nodes["pendulum_controller"].loop.controller) is QuickPendulumLaw
    out = graph.swing("swing_up")
    assert out["success"], out
    assert out["max_angle_from_up_in_hold_deg"] < 2.0
    # the paper's law on the same graph: a quicker law tracks the swing-up more tightly
    paper = swing("swing_up")
    assert paper["success"], paper
    assert out["max_position_error"]["swing_up"] < paper["max_position_error"]["swing_up"]


def test_the_quick_law_goes_up_and_down_in_the_graph_of_processes(twokpi_graph):
    graph = twokpi_graph(QUICK, processes=True)
    out = graph.swing("up_hold_down", hold_time=1.0)
    assert out["success"], out
    assert out["max_angle_from_down_at_end_deg"] < 2.0


def test_a_sweep_case_runs_the_quick_law_on_the_harness():
    from twokpi.sweep.case_run import plan_reference, run_case
    from twokpi.sweep.params import defaults, parse_set

    params = {**defaults(), **parse_set(["pendulum_law=quick", "hold=1"])}
    figures = run_case(params, plan_reference(1.0))["figures"]
    assert figures["success"], figures
