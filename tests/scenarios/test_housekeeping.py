"""The loop's garbage collection: off inside collection_between_ticks, restored on exit."""

import gc
import weakref

import pytest

from scenarios.sim.housekeeping import collect, collection_between_ticks


def test_no_automatic_collection_inside_and_everything_restored_after():
    gc.enable()
    before = gc.get_freeze_count()
    with collection_between_ticks():
        assert not gc.isenabled()
        assert gc.get_freeze_count() > before  # what existed is frozen
    assert gc.isenabled() and gc.get_freeze_count() == before


def test_an_error_inside_restores_the_collector_too():
    gc.enable()
    with pytest.raises(RuntimeError), collection_between_ticks():
        raise RuntimeError("a run that fails half-way")
    assert gc.isenabled() and gc.get_freeze_count() == 0


class _Node:
    pass


def test_a_cycle_made_inside_waits_for_collect_which_frees_it():
    with collection_between_ticks():
        node = _Node()
        node.itself = node
        alive = weakref.ref(node)
        del node
        # 10^4 live objects: far past the automatic threshold (700 more allocations than frees)
        kept = [_Node() for _ in range(10_000)]
        assert alive() is not None  # no automatic collection ran
        del kept
        collect()  # a period's boundary
        assert alive() is None
