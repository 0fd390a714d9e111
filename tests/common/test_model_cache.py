"""The model cache of the common layer: where models go, and what tells two trained models apart."""
import dataclasses
from pathlib import Path
from typing import ClassVar

from phyplan_agents.common.model_cache import ModelCache, default_cache_dir, fingerprint_of, task_fingerprint_of

LAUNCH = "phyplan/Launch-v0"


@dataclasses.dataclass
class TinyConfig:
    """The fields a cached agent's config has: where it is cached, what trains, what acts only in a context."""

    cache_dir: Path | None = None
    train_steps: int = 200
    candidates: int = 200

    in_context_fields: ClassVar[tuple[str, ...]] = ("candidates",)


def test_the_cache_keys_on_task_seed_config_and_samples(tmp_path):
    cache, config = ModelCache(tmp_path, "dqn"), TinyConfig()
    paths = {cache.path(LAUNCH, 0, fingerprint_of(config, 200), ".pt"),
             cache.path("phyplan/Bounce-v0", 0, fingerprint_of(config, 200), ".pt"),
             cache.path(LAUNCH, 1, fingerprint_of(config, 200), ".pt"),
             cache.path(LAUNCH, 0, fingerprint_of(config, 199), ".pt"),
             cache.path(LAUNCH, 0, fingerprint_of(TinyConfig(train_steps=201), 200), ".pt")}
    paths.add(cache.path(LAUNCH, 0, fingerprint_of(config, 200, version=2), ".pt"))  # the agent's code changed
    # The task was revised: its reference construction or its goal distribution.
    launch = task_fingerprint_of(LAUNCH)
    for revised in ({**launch, "construction": [11]}, {**launch, "goal": {**launch["goal"], "sampler": "elsewhere"}}):
        paths.add(cache.path(LAUNCH, 0, fingerprint_of(config, 200, task=revised), ".pt"))
    assert len(paths) == 8
    # Neither where the cache lives nor how the model is used within a context changes the model.
    assert fingerprint_of(TinyConfig(cache_dir=tmp_path, candidates=5), 200) == fingerprint_of(config, 200)


def test_cache_location_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("PHYPLAN_MODEL_CACHE", raising=False)
    monkeypatch.setenv("PHYPLAN_CACHE_DIR", str(tmp_path))
    assert default_cache_dir() == tmp_path / "models"
    monkeypatch.setenv("PHYPLAN_MODEL_CACHE", str(tmp_path / "elsewhere"))
    assert default_cache_dir() == tmp_path / "elsewhere"
    monkeypatch.setenv("PHYPLAN_MODEL_CACHE", "off")
    assert default_cache_dir() is None
    assert ModelCache(None, "dqn").path(LAUNCH, 0, {}, ".pt") is None


def test_a_cached_model_counts_only_with_a_record_of_the_same_code_and_fingerprint(tmp_path, monkeypatch):
    from phyplan_agents.common import model_cache

    cache, fingerprint = ModelCache(tmp_path, "dqn"), fingerprint_of(TinyConfig(), 200)
    path = cache.path(LAUNCH, 0, fingerprint, ".pt")
    assert cache.reusable(path, fingerprint) is None  # nothing there
    path.parent.mkdir(parents=True)
    path.write_bytes(b"a model without a record")
    assert cache.reusable(path, fingerprint) is None  # trained by a run that recorded nothing
    monkeypatch.setattr(model_cache, "code_identity", lambda: "abc123")
    record = model_cache.fit_record(fingerprint, 200, 1.5, 1.2)
    cache.write(path, lambda temporary: temporary.write_bytes(b"model"), record)
    assert path.read_bytes() == b"model" and model_cache.record_path(path).exists()
    assert cache.reusable(path, fingerprint) == record and record["real_trials"] == 200 and record["code"] == "abc123"
    assert cache.reusable(path, fingerprint_of(TinyConfig(), 199)) is None  # another fingerprint
    monkeypatch.setattr(model_cache, "code_identity", lambda: "def456")
    assert cache.reusable(path, fingerprint) is None  # trained by other code
