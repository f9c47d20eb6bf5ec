"""server/settings.py: the caller's value, else the variable, else the default; a refused value names its source."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.settings import ENV_VARIABLES, Settings


def test_defaults_without_environment() -> None:
    s = Settings.from_env({})
    assert s == Settings()
    assert (s.token, s.dask_scheduler, s.allowed_hosts, s.test_jobs, s.heavy_threads) == (None, None, (), False, 1)
    assert (s.max_accel_g, s.max_angular_accel_deg_s2, dict(s.http_limits)) == (100.0, 10_000.0, {})


def test_the_environment_fills_what_the_caller_left_out() -> None:
    env = {"MOTIONTUNE_TOKEN": "t" * 20, "MOTIONTUNE_DASK_SCHEDULER": "tcp://10.0.0.5:8786",
           "MOTIONTUNE_MAX_ACCEL_G": "12.5", "MOTIONTUNE_ALLOWED_HOSTS": "a.example, b.example",
           "MOTIONTUNE_TEST_JOBS": "1", "MOTIONTUNE_HEAVY_THREADS": "3", "MOTIONTUNE_WEB_DIR": "/w",
           "MOTIONTUNE_MAX_CONNECTIONS": "7", "MOTIONTUNE_BODY_GRACE_S": "0.5"}
    s = Settings.from_env(env, data_dir="d", allowed_hosts=("c.example",))
    assert s.data_dir == Path("d") and s.web_dir == Path("/w")
    assert s.token == "t" * 20 and s.dask_scheduler == "tcp://10.0.0.5:8786" and s.max_accel_g == 12.5
    assert s.allowed_hosts == ("c.example", "a.example", "b.example")  # the option's and the variable's
    assert s.test_jobs is True and s.heavy_threads == 3
    assert dict(s.http_limits) == {"max_connections": 7, "body_grace_s": 0.5}
    given = Settings.from_env(env, token="u" * 20, max_accel_g=3.0, test_jobs=False, dask_scheduler="tcp://h:1")
    assert (given.token, given.max_accel_g, given.test_jobs, given.dask_scheduler) == ("u" * 20, 3.0, False, "tcp://h:1")


@pytest.mark.parametrize(("env", "given", "message"), [
    ({"MOTIONTUNE_MAX_ACCEL_G": "lots"}, {}, "MOTIONTUNE_MAX_ACCEL_G: 'lots' is not a number"),
    ({"MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2": "-1"}, {}, "MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2: must be a positive"),
    ({}, {"max_accel_g": 0.0}, "--max-accel-g: must be a positive finite number"),
    ({"MOTIONTUNE_MIN_BODY_RATE": "0"}, {}, "MOTIONTUNE_MIN_BODY_RATE: must be a positive number"),
    ({"MOTIONTUNE_HEAVY_THREADS": "two"}, {}, "MOTIONTUNE_HEAVY_THREADS: 'two' is not a whole number"),
])
def test_a_refused_value_names_the_option_or_variable(env: dict[str, str], given: dict[str, float],
                                                       message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        Settings.from_env(env, **given)


def test_settings_are_frozen_and_know_their_fields() -> None:
    s = Settings.from_env({})
    with pytest.raises(AttributeError):
        s.token = "x"  # type: ignore[misc]
    with pytest.raises(TypeError, match="unknown settings: nope"):
        Settings.from_env({}, nope=1)
    assert set(ENV_VARIABLES) <= set(Settings.__dataclass_fields__)
