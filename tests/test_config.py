"""Config loading: the shipped file, overlays, and clear errors naming key, value and allowed range."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrc_viz.config import DEFAULT_PATH, ConfigError, load_config


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "user.yaml"
    p.write_text(text)
    return p


def test_shipped_config_loads_with_paper_values():
    cfg = load_config()
    assert cfg.safety.d_s == 0.30 and cfg.safety.d_u == 0.05
    assert cfg.camera.rate_hz == 30.0 and cfg.control.rate_hz == 1000.0
    assert len(cfg.workcell.slots) == 4


def test_every_tunable_in_the_shipped_file_has_a_comment():
    # "every tunable with its unit in a comment": each scalar or list leaf carries a comment
    # on its line, or its parent mapping does (the slot and box entries).
    missing = []
    for line in DEFAULT_PATH.read_text().splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped.endswith(":") or " #" in line:
            continue
        missing.append(line)
    assert missing == []


def test_overlay_changes_only_given_keys(tmp_path):
    cfg = load_config(write(tmp_path, "safety:\n  d_s: 0.4\n"))
    assert cfg.safety.d_s == 0.4
    assert cfg.safety.d_u == 0.05
    assert cfg.dmp == load_config().dmp


def test_unknown_key_is_named_with_the_allowed_keys(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown key dmp\.Kp; allowed under dmp: K_p, K_o"):
        load_config(write(tmp_path, "dmp:\n  Kp: 3\n"))


def test_wrong_type_names_key_and_value(tmp_path):
    with pytest.raises(ConfigError, match=r"dmp\.n_basis = 2\.5: must be an integer"):
        load_config(write(tmp_path, "dmp:\n  n_basis: 2.5\n"))
    with pytest.raises(ConfigError, match=r"safety\.d_s = 'far': must be a number \(m\)"):
        load_config(write(tmp_path, "safety:\n  d_s: far\n"))
    # YAML 1.1 reads an exponent without a sign as text: the error says how to write it
    with pytest.raises(
        ConfigError, match=r"'1e9': must be a number \(s\); YAML reads 1e9 as text, write 1\.0e\+9"
    ):
        load_config(write(tmp_path, "supervisor:\n  worker: {patience: 1e9}\n"))


def test_out_of_range_names_allowed_range(tmp_path):
    with pytest.raises(ConfigError, match=r"dmp\.K_p = -5\.0.*allowed is > 0\.0"):
        load_config(write(tmp_path, "dmp:\n  K_p: -5\n"))
    with pytest.raises(ConfigError, match=r"app\.port = 70000.*<= 65535"):
        load_config(write(tmp_path, "app:\n  port: 70000\n"))


def test_choice_and_vector_errors(tmp_path):
    with pytest.raises(
        ConfigError, match=r"safety\.mode = 'fast': must be one of 'paper', 'iso_ts_15066'"
    ):
        load_config(write(tmp_path, "safety:\n  mode: fast\n"))
    with pytest.raises(
        ConfigError,
        match=r"workcell\.robot_base\.position = \[1, 2\]: must be a list of 3 numbers \(m\)",
    ):
        load_config(write(tmp_path, "workcell:\n  robot_base:\n    position: [1, 2]\n"))
    with pytest.raises(ConfigError, match=r"workcell\.start_area\.size\[0\] = -0\.1"):
        load_config(
            write(tmp_path, "workcell:\n  start_area: {center: [0, 0, 0], size: [-0.1, 1, 1]}\n")
        )


def test_cross_field_rule_d_u_below_d_s(tmp_path):
    with pytest.raises(
        ConfigError, match=r"safety\.d_u = 0\.4 must be smaller than safety\.d_s = 0\.3"
    ):
        load_config(write(tmp_path, "safety:\n  d_u: 0.4\n"))


def test_missing_slot_field_and_duplicate_names(tmp_path):
    with pytest.raises(ConfigError, match=r"missing key workcell\.slots\[1\]\.position"):
        load_config(
            write(
                tmp_path,
                "workcell:\n  slots:\n    - {name: a, position: [0, 0, 0]}\n    - {name: b}\n",
            )
        )
    with pytest.raises(ConfigError, match="slot names must be unique"):
        load_config(
            write(
                tmp_path,
                "workcell:\n  slots:\n    - {name: a, position: [0, 0, 0]}\n    - {name: a, position: [1, 0, 0]}\n",
            )
        )


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(write(tmp_path, "dmp: [unclosed\n"))
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(write(tmp_path, "- 1\n- 2\n"))


def test_bool_is_not_a_number(tmp_path):
    with pytest.raises(ConfigError, match=r"dmp\.alpha_x = True: must be a number"):
        load_config(write(tmp_path, "dmp:\n  alpha_x: true\n"))
