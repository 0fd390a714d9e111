"""The context stream: a fresh test seed draws new test contexts, and the dev split's never changes."""
from phyplan_agents import UnitSpec
from phyplan_agents.eval.contexts import CONTEXT_SEED, context_goal


def test_a_fresh_test_seed_draws_new_test_contexts_and_never_changes_dev():
    assert not (context_goal("Launch", "test", 0, 7) == context_goal("Launch", "test", 0)).all()
    fresh = UnitSpec(agent="a", entry_point="m:A", task="Launch", split="test", test_seed=7)
    dev = UnitSpec(agent="a", entry_point="m:A", task="Launch", split="dev", test_seed=7)
    assert fresh.header()["context_seed"] == 7 and dev.header()["context_seed"] == CONTEXT_SEED
    assert (dev.context_goal(3) == context_goal("Launch", "dev", 3)).all()
