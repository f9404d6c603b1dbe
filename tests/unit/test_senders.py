"""core/senders.py: a topic's samples are taken only while its one publisher is its sender."""

from __future__ import annotations

import pytest
from twokpi.core.senders import TRUSTED, UNKNOWN_NODE, Publisher, judge

SENDER = "/derivator"
GENUINE = Publisher("derivator", "/", "01aa")
ROGUE = Publisher("rogue", "/", "02bb")
NAMESAKE = Publisher("derivator", "/", "03cc")
ELSEWHERE = Publisher("derivator", "/other", "04dd")
UNNAMED = Publisher(UNKNOWN_NODE, "_NODE_NAMESPACE_UNKNOWN_", "05ee")


def test_the_sender_alone_is_trusted():
    assert judge(SENDER, 1, [GENUINE]) is TRUSTED
    # a sample of a writer that has just left: it was the sender's
    assert judge(SENDER, 0, [GENUINE]) is TRUSTED
    # the sender started again beside its dead writer, which DDS keeps until its lease ends
    assert judge(SENDER, 2, [GENUINE, NAMESAKE]) is TRUSTED


@pytest.mark.parametrize("publishers, intruders", [
    ([GENUINE, ROGUE], [ROGUE]),
    ([ROGUE], [ROGUE]),
    ([GENUINE, ELSEWHERE], [ELSEWHERE]),          # the same name in another namespace
    ([GENUINE, ROGUE, UNNAMED], [ROGUE]),
], ids=["beside", "instead", "namespace", "with an unnamed one"])
def test_any_other_publisher_makes_the_topic_foreign_and_is_named(publishers, intruders):
    verdict = judge(SENDER, len(publishers), publishers)
    assert verdict.code == "foreign"
    assert list(verdict.intruders) == intruders
    for p in intruders:
        assert p.gid in verdict.why and p.full_name in verdict.why


@pytest.mark.parametrize("matched, publishers", [
    (1, []),                   # matched by DDS, not yet on the graph
    (2, [GENUINE]),            # a second writer matched before the graph lists it
    (1, [UNNAMED]),            # listed, its node not yet named
    (2, [GENUINE, UNNAMED]),
    (0, []),
])
def test_a_publisher_the_graph_has_not_named_leaves_the_topic_unconfirmed(matched, publishers):
    assert judge(SENDER, matched, publishers).code == "unconfirmed"


def test_a_publisher_names_itself_with_its_namespace_and_gid():
    assert str(Publisher("rogue", "/lab", "0a0b")) == "/lab/rogue (gid 0a0b)"
    assert Publisher("sim", "/", "00").full_name == "/sim"
