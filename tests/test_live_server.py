"""The server's live settings and the watch rule, without sockets: ``serve``'s live options are checked
(ValueError naming the option), and the token middleware opens exactly the live watch routes, on GET only."""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import json
from pathlib import Path

import httpx
import pytest
from starlette.applications import Starlette
from starlette.responses import JSONResponse
from starlette.routing import Route

from server.api.live import WATCH_PATHS
from server.live.config import LiveConfig, add_serve_arguments, config_from_args
from server.security import TokenMiddleware


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_serve_arguments(p)
    return p.parse_args(list(argv))


def test_no_live_options_no_live_session() -> None:
    assert config_from_args(_args()) is None


def test_options_and_config_file(tmp_path: Path) -> None:
    cfg = config_from_args(_args("--live-input", "fgnetfdm://127.0.0.1:5599", "--live-output", "mbe://127.0.0.1:7000"))
    assert cfg == LiveConfig("fgnetfdm://127.0.0.1:5599", "mbe://127.0.0.1:7000")
    f = tmp_path / "live.json"
    f.write_text(json.dumps({"input": "xplane://127.0.0.1:49000", "output": "mbe://127.0.0.1:7000", "rate_hz": 500}))
    cfg = config_from_args(_args("--live-config", str(f), "--live-rate", "200"))
    assert cfg is not None and cfg.input.startswith("xplane://") and cfg.rate_hz == 200.0   # the option wins


@pytest.mark.parametrize("argv, says", [
    (("--live-input", "fgnetfdm://127.0.0.1:5599"), "needs both"),
    (("--live-input", "udp://127.0.0.1:5599", "--live-output", "mbe://127.0.0.1:7000"), "--live-input"),
    (("--live-input", "fgnetfdm://127.0.0.1:5599", "--live-output", "mbe://127.0.0.1"), "--live-output"),
    (("--live-input", "fgnetfdm://127.0.0.1:5599", "--live-output", "mbe://127.0.0.1:7000", "--live-rate", "5"),
     "--live-rate"),
    (("--live-input", "fgnetfdm://127.0.0.1:5599", "--live-output", "6dof2000e://127.0.0.1:7000"), "60 Hz"),
])
def test_bad_live_options_name_the_option(argv: tuple[str, ...], says: str) -> None:
    with pytest.raises(ValueError, match=says):
        config_from_args(_args(*argv))


def test_config_file_with_an_unknown_key_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "live.json"
    f.write_text(json.dumps({"input": "fgnetfdm://127.0.0.1:1", "output": "mbe://127.0.0.1:2", "target": "x"}))
    with pytest.raises(ValueError, match="unknown keys"):
        config_from_args(_args("--live-config", str(f)))


def test_the_token_opens_only_the_watch_and_only_for_reading() -> None:
    async def ok(_req: object) -> JSONResponse:
        return JSONResponse({"ok": True})

    paths = ["/api/live", "/api/live/events", "/api/live/engage", "/api/live/park", "/api/trajectories"]
    app = TokenMiddleware(Starlette(routes=[Route(p, ok, methods=["GET", "POST"]) for p in paths]),
                          token="a-token-of-16-chars", open_get=WATCH_PATHS)

    async def go() -> dict[tuple[str, str], int]:
        out = {}
        async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1") as c:
            for p in paths:
                for m in ("GET", "POST"):
                    out[(m, p)] = (await c.request(m, p)).status_code
            out[("POST+token", "/api/live/engage")] = (await c.post(
                "/api/live/engage", headers={"Authorization": "Bearer a-token-of-16-chars"})).status_code
        return out

    # its own thread and loop: independent of whatever loop an earlier test left set on this thread
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        got = pool.submit(asyncio.run, go()).result()
    assert got[("GET", "/api/live")] == 200 and got[("GET", "/api/live/events")] == 200
    assert got[("POST", "/api/live")] == 401 and got[("POST", "/api/live/events")] == 401
    assert got[("GET", "/api/live/engage")] == 401 and got[("POST", "/api/live/engage")] == 401
    assert got[("POST", "/api/live/park")] == 401
    assert got[("GET", "/api/trajectories")] == 401
    assert got[("POST+token", "/api/live/engage")] == 200
