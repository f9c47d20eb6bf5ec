"""The 3D viewer through the API's own port: ``GET /viewer/`` serves viser's client page and the
websocket at ``/viewer`` is relayed to the viser server, which itself only listens on 127.0.0.1.

So the viewer sits behind the same access-token check as the API and the page (the token
middleware covers websockets too), and a deployment exposes one port.  viser's client opens its
websocket at the page's own address (``ws://host:port/viewer``), which is why the page lives at
``/viewer/``.
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path

from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse

from .apierror import ApiBusy
from .viewer import RELAY_HEADER

log = logging.getLogger("motiontune.viewer")

router = APIRouter(tags=["3D viewer"], include_in_schema=False)


def _client_page() -> Path:
    import viser

    return Path(viser.__file__).parent / "client" / "build" / "index.html"


@router.get("/viewer/")
async def viewer_page(request: Request) -> FileResponse:
    st = request.app.state.mt
    if st.viewer is None or st.viewer.port is None:
        raise ApiBusy("the 3D viewer is not running", status=503)
    return FileResponse(_client_page(), media_type="text/html; charset=utf-8")


@router.websocket("/viewer")
async def viewer_socket(ws: WebSocket) -> None:
    from websockets.asyncio.client import connect

    st = ws.app.state.mt
    if st.viewer is None or st.viewer.port is None:
        await ws.close(code=1011)
        return
    protocols = [p.strip() for p in ws.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    try:
        upstream = await connect(f"ws://127.0.0.1:{st.viewer.port}", subprotocols=protocols or None,  # type: ignore[arg-type]
                                 max_size=None, compression=None, open_timeout=10,
                                 additional_headers={RELAY_HEADER: st.viewer.relay_key})
    except (OSError, TimeoutError) as e:
        log.warning("3D viewer relay: cannot reach viser: %s", e)
        await ws.close(code=1011)
        return
    await ws.accept(subprotocol=upstream.subprotocol)

    async def to_viser() -> None:
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            data = msg.get("bytes")
            await upstream.send(data if data is not None else msg.get("text") or "")

    async def to_page() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await ws.send_bytes(data)
            else:
                await ws.send_text(data)

    # A closed tab, a reload or a dropped network shows up here as a disconnect on one side or the
    # other, mid-send or mid-receive: that is how a viewer session normally ends, so it is one
    # INFO line, never a traceback.  Anything else is logged once, briefly, and the relay ends.
    tasks = [asyncio.create_task(to_viser()), asyncio.create_task(to_page())]
    reason = "closed"
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for t in done:
            exc = t.exception()
            if exc is not None:
                reason = _disconnect_reason(exc)
    except asyncio.CancelledError:
        reason = "server shutting down"
        raise
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        try:
            await upstream.close()
        except Exception:  # noqa: BLE001 - viser side already gone
            pass
        try:
            await ws.close()
        except Exception:  # noqa: BLE001 - already closed by the page (WebSocketDisconnect / RuntimeError)
            pass
        log.info("3D viewer connection ended (%s)", reason)


def _disconnect_reason(exc: BaseException) -> str:
    from websockets.exceptions import ConnectionClosed

    if isinstance(exc, WebSocketDisconnect):
        return f"page disconnected, code {exc.code}"
    if isinstance(exc, ConnectionClosed):
        return "viser closed the connection"
    if isinstance(exc, OSError | RuntimeError):
        return f"dropped: {type(exc).__name__}"
    log.warning("3D viewer relay stopped: %s: %s", type(exc).__name__, exc)
    return "relay error"
