"""Helpers shared by the learning baselines' tests (DQN, PPO, MBPO): they all fit on Launch."""
import gymnasium as gym

from phyplan_agents import UnitSpec, get_agent, run_unit
from phyplan_agents.eval import provenance, results

LAUNCH = "phyplan/Launch-v0"


class CountingFactory:
    """A ``make_env`` that counts the real trials of the envs it built."""

    def __init__(self, env_id: str = LAUNCH):
        self.env_id, self.steps = env_id, 0

    def __call__(self, **kwargs):
        env = gym.make(self.env_id, **kwargs)
        original_step = env.step

        def counted(action):
            self.steps += 1
            return original_step(action)

        env.step = counted
        return env


def refuse_env(**kwargs):
    raise AssertionError("a cached model must load without building an env")


def fit_then_load_from_cache(make_agent, budget: int, seed: int, cache_dir, cached_files: str):
    """A freshly trained agent and one that loads the same model from ``cache_dir`` without a real trial.

    ``cached_files`` is the glob (relative to ``cache_dir``) the one cached model must match.
    """
    trained = make_agent()
    trained.fit(LAUNCH, budget=budget, seed=seed, make_env=CountingFactory())
    assert len(list(cache_dir.glob(cached_files))) == 1
    loaded = make_agent()
    loaded.fit(LAUNCH, budget=budget, seed=seed, make_env=refuse_env)
    return trained, loaded


def assert_registered_and_runs_in_the_harness(name: str, paper_name: str, entry_point, fit_budget: int,
                                              results_root: str) -> None:
    """``name`` is registered as a trainer and one tiny unit (fit, then a 2-trial context) runs."""
    spec = get_agent(name)
    assert spec.paper_name == paper_name and spec.fit_budget > 0 and spec.check_available() == (True, "")
    unit = UnitSpec(agent=name, entry_point=entry_point, task="Launch", contexts=1, trials=2, fit_budget=fit_budget,
                    results_root=results_root)
    data = results.read_json(run_unit(unit))
    (fit,) = data["fits"]
    assert fit["error"] is None and fit["real_trials"] == fit_budget
    # The unit records how its model was trained: by this code, now, on the whole budget.
    assert fit["model"]["cached"] is False and fit["model"]["real_trials"] == fit_budget
    assert fit["model"]["code"] == provenance.code_identity()
    (context,) = data["contexts"]
    assert context["status"] == "ok", context["error"]
