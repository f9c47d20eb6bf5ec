"""The server's error tree (server/apierror.py) and its one handler (server/errors.py).

In-process: a bare FastAPI app with only the error handlers installed, routes that raise each error,
requests through httpx's ASGI transport.  The end-to-end shapes (which route answers what) are in
test_api.py, test_jobs.py and test_hardening.py against a real server.
"""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest
from fastapi import FastAPI

from server.apierror import ApiBusy, ApiConflict, ApiError, ApiInvalid, ApiNotFound
from server.errors import install_error_handlers
from server.store import Conflict, NotFound, StoreError

CASES: dict[str, tuple[Exception, int, str]] = {
    "not-found": (ApiNotFound("trajectory 'x' not found"), 404, "trajectory 'x' not found"),
    "invalid": (ApiInvalid("params: axes.roll.gain = 1.5 is outside (0, 1]"), 422,
                "params: axes.roll.gain = 1.5 is outside (0, 1]"),
    "invalid-400": (ApiInvalid("bad request", status=400), 400, "bad request"),
    "too-large": (ApiInvalid("the file is larger than 50 MB", status=413), 413, "the file is larger than 50 MB"),
    "conflict": (ApiConflict("job 1 is already done"), 409, "job 1 is already done"),
    "busy": (ApiBusy("too many jobs"), 429, "too many jobs"),
    "unavailable": (ApiBusy("the 3D viewer is not running", status=503), 503, "the 3D viewer is not running"),
    "store-not-found": (NotFound("parameter set", "nope"), 404, "parameter set 'nope' not found"),
    "store-job": (NotFound("job", "²"), 404, "job '²' not found"),
}


def _app() -> FastAPI:
    app = FastAPI()
    install_error_handlers(app)

    @app.get("/raise/{case}")
    async def boom(case: str) -> None:
        raise CASES[case][0]

    @app.get("/retry")
    async def retry() -> None:
        raise ApiBusy("too many jobs", headers={"Retry-After": "5"})

    return app


def _get(app: FastAPI, path: str) -> httpx.Response:
    async def run() -> httpx.Response:
        async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1") as c:
            return await c.get(path)

    # in a thread of its own: Playwright's sync API (browser tests in the same session) keeps an event loop
    # running in the main thread, where asyncio.run would refuse to start
    with ThreadPoolExecutor(1) as ex:
        return ex.submit(asyncio.run, run()).result()


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_error_answers_its_status_and_one_line_detail(case: str) -> None:
    _, status, detail = CASES[case]
    r = _get(_app(), f"/raise/{case}")
    assert r.status_code == status
    assert r.headers["content-type"] == "application/json"
    assert r.json() == {"detail": detail}


def test_headers_of_an_error_reach_the_client() -> None:
    r = _get(_app(), "/retry")
    assert r.status_code == 429 and r.headers["retry-after"] == "5" and r.json() == {"detail": "too many jobs"}
    r = _get(_app(), "/raise/busy")
    assert "retry-after" not in r.headers  # none unless the error carries one


def test_every_class_of_the_tree_has_a_case() -> None:
    tree = set(ApiError.__subclasses__())
    assert tree == {ApiNotFound, ApiInvalid, ApiConflict, ApiBusy}
    assert tree <= {type(e) for e, _, _ in CASES.values()}


def test_a_class_refuses_a_status_it_does_not_answer() -> None:
    with pytest.raises(ValueError, match="ApiConflict cannot answer 404"):
        ApiConflict("x", status=404)
    with pytest.raises(ValueError, match="ApiNotFound cannot answer 500"):
        ApiNotFound("x", status=500)
    assert ApiInvalid("x").status == 422 and ApiBusy("x").status == 429


def test_the_app_has_one_handler_for_the_tree_and_the_store() -> None:
    from server.app import create_app
    from server.settings import Settings

    app: Any = create_app(Settings.from_env(data_dir="/nonexistent-not-opened", viewer=False, warm_up=False))
    # (the lifespan never runs)
    handlers = app.exception_handlers
    assert handlers[ApiError] is handlers[StoreError]
    assert NotFound not in handlers and Conflict not in handlers  # the base's handler answers both
    # no handler of its own for a subclass: they all go through the one for ApiError
    assert not {ApiNotFound, ApiInvalid, ApiConflict, ApiBusy} & set(handlers)
