"""The registry of navigation algorithms (``algorithms.py``): the one list the ``Algorithm`` key chooses from, each
algorithm's keys declared once and part of the navigator's, each built from a ``.conf``."""

import pytest

from rclaser.components.navigator.algorithms import REGISTRY, algorithm_params
from rclaser.components.navigator.worker import PARAMS, NavigatorWorker, navigator_of
from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import parse_conf_text


def test_the_algorithm_key_offers_exactly_the_registry():
    (algorithm,) = [p for p in PARAMS if p.key == "Algorithm"]
    assert tuple(algorithm.choices) == tuple(REGISTRY)
    assert algorithm.default == next(iter(REGISTRY))


def test_every_key_is_declared_once_and_each_algorithms_keys_are_the_navigators():
    keys = [p.key for p in PARAMS]
    assert len(keys) == len(set(keys)), sorted(k for k in keys if keys.count(k) > 1)
    assert {p.key for p in algorithm_params()} <= set(keys)


@pytest.mark.parametrize("name", list(REGISTRY))
def test_each_algorithm_is_built_from_a_conf_with_its_own_keys(name):
    entry = REGISTRY[name]
    assert entry.params, f"{name} declares no keys"
    cfg = config_of(NavigatorWorker, parse_conf_text(f"Algorithm = {name}\n", path="nav.conf"))
    nav = navigator_of(cfg)
    assert type(nav.algorithm) is type(entry.build(cfg))
    assert hasattr(nav.algorithm, "decide") and hasattr(nav.algorithm, "reset")
