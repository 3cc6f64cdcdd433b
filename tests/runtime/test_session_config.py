"""Zenoh settings from the .conf: keys, a JSON5 file underneath them, and bad values."""

from __future__ import annotations

import json

import pytest

from rclaser.components.runtime.conf import ConfigError, parse_conf_text, resolve
from rclaser.components.runtime.session import zenoh_config
from rclaser.components.runtime.zenoh_keys import ZENOH_PARAMS


def config(text: str, tmp_path):
    conf = tmp_path / "c.conf"
    conf.write_text(text)
    return resolve(parse_conf_text(text, path=str(conf)), ZENOH_PARAMS)


def get(zc, key: str):
    return json.loads(zc.get_json(key))


def test_defaults_peer_multicast_and_a_one_second_lease(tmp_path):
    zc = zenoh_config(config("", tmp_path))
    assert get(zc, "mode") == "peer"
    assert get(zc, "scouting/multicast/enabled") is True
    assert get(zc, "transport/link/tx/lease") == 1000
    assert get(zc, "transport/shared_memory/enabled") is True


def test_keys_set_endpoints_and_mode(tmp_path):
    zc = zenoh_config(config("Zenoh.Mode = client\nZenoh.Connect = tcp/10.0.0.5:7447, tcp/10.0.0.6:7447\n"
                             "Zenoh.Listen = tcp/0.0.0.0:7448\nZenoh.Scouting = false\nZenoh.LeaseMs = 500\n",
                             tmp_path))
    assert get(zc, "mode") == "client"
    assert get(zc, "connect/endpoints") == ["tcp/10.0.0.5:7447", "tcp/10.0.0.6:7447"]
    assert get(zc, "listen/endpoints") == ["tcp/0.0.0.0:7448"]
    assert get(zc, "scouting/multicast/enabled") is False and get(zc, "transport/link/tx/lease") == 500


def test_json5_file_is_applied_first_and_the_keys_override_it(tmp_path):
    (tmp_path / "z.json5").write_text("{ // a Zenoh config\n  mode: 'router',\n"
                                      "  listen: { endpoints: ['tcp/127.0.0.1:7555'] },\n"
                                      "  scouting: { gossip: { enabled: false } },\n}\n")
    zc = zenoh_config(config("Zenoh.Config = z.json5\nZenoh.Mode = peer\n", tmp_path))
    assert get(zc, "mode") == "peer"  # the key wins
    assert get(zc, "listen/endpoints") == ["tcp/127.0.0.1:7555"]  # from the file
    assert get(zc, "scouting/gossip/enabled") is False


def test_missing_or_bad_json5_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="Zenoh.Config: no such file"):
        zenoh_config(config("Zenoh.Config = nope.json5\n", tmp_path))
    (tmp_path / "bad.json5").write_text("{ mode: ")
    with pytest.raises(ConfigError, match="Zenoh.Config: bad Zenoh config"):
        zenoh_config(config("Zenoh.Config = bad.json5\n", tmp_path))
    with pytest.raises(ConfigError, match="Zenoh rejects listen/endpoints"):
        zenoh_config(config("Zenoh.Listen = not-an-endpoint\n", tmp_path))
