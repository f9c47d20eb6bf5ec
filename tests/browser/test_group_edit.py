"""Issue 12, making and deleting a trajectory group in the dashboard (real Chromium, real server):
a group made from two stored trajectories and one CSV uploaded in the form and marked held out is
stored as asked and selected, its member table shows the three members; a name in use and an
all-held-out group are refused with the server's message next to the field and store nothing; the
group deleted from the card is gone from the picker and the API while its trajectories stay."""

from __future__ import annotations

import json
import shutil
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from mt_browser import ARTIFACTS, REPO, Server, open_dashboard, shot, wait_js

pytestmark = [pytest.mark.browser, pytest.mark.timeout(600)]

UPLOAD = REPO / "tests" / "data" / "families" / "test_pulses" / "pulse_c.csv"
NAME = "pulses x3"


def _get(url: str) -> list[dict[str, object]]:
    with urllib.request.urlopen(url, timeout=60) as r:
        return json.loads(r.read())  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def edit_server(tmp_path_factory: pytest.TempPathFactory, artifacts: Path) -> Iterator[Server]:
    """A server whose samples are two double pulses and the Shuttle's two sets (no family, no group)."""
    base = tmp_path_factory.mktemp("mt-group-edit-browser")
    samples = base / "samples"
    samples.mkdir()
    for f in ("double_pulse_surge.csv", "double_pulse_sway.csv", "shuttle_standard.json", "shuttle_optimised.json"):
        shutil.copy(REPO / "sample_trajectories" / f, samples / f)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOTIONTUNE_SAMPLES_DIR", str(samples))
        srv = Server(base / "data", artifacts / "browser-group-edit-server.log").start()
    try:
        yield srv
    finally:
        srv.stop()
        shutil.rmtree(base, ignore_errors=True)


def member_rows(page) -> list[dict[str, object]]:  # type: ignore[no-untyped-def]
    return page.evaluate("""() => [...document.querySelectorAll('#group-form-members .member')].map((r) => ({
        id: r.dataset.id, fresh: r.classList.contains('fresh'), text: r.textContent.trim(),
        pick: r.querySelector('.m-pick').checked, held: r.querySelector('.m-held').checked}))""")


def open_form(page, n_rows: int) -> None:  # type: ignore[no-untyped-def]
    page.click("#group-new")
    wait_js(page, "(n) => !document.getElementById('group-form').hidden && "
                  "document.querySelectorAll('#group-form-members .member').length === n", n_rows)


def tick(page, tid: str, what: str = "m-pick") -> None:  # type: ignore[no-untyped-def]
    page.check(f"#group-form-members .member[data-id='{tid}'] .{what}")


def card_shot(page, name: str) -> None:  # type: ignore[no-untyped-def]
    """The full page and, to look at closely, the trajectory card alone (``<name>-card.png``)."""
    shot(page, name)
    page.locator("#traj-panel").screenshot(path=str(ARTIFACTS / f"{name}-card.png"))


def group_options(page) -> list[dict[str, str]]:  # type: ignore[no-untyped-def]
    return page.evaluate("() => [...document.querySelectorAll('#traj-select optgroup[label=groups] option')]"
                         ".map((o) => ({value: o.value, text: o.textContent}))")


def test_make_refuse_and_delete_a_group(page, edit_server: Server) -> None:  # type: ignore[no-untyped-def]
    url = edit_server.url
    stored = _get(url + "api/trajectories")
    assert len(stored) == 2 and _get(url + "api/groups") == []
    open_dashboard(page, edit_server)
    assert page.locator("#group-form").is_hidden() and page.locator("#group-delete").is_hidden()
    assert group_options(page) == []

    # the form: both stored trajectories listed, none ticked; a CSV uploaded in it is stored and ticked
    open_form(page, 2)
    rows = member_rows(page)
    assert [r["id"] for r in rows] == [t["id"] for t in stored] and not any(r["pick"] for r in rows)
    page.fill("#group-form-name", NAME)
    page.fill("#group-form-desc", "two double pulses and a held-out pulse")
    tick(page, str(stored[0]["id"]))
    tick(page, str(stored[1]["id"]))
    page.set_input_files("#group-form-files", str(UPLOAD))
    wait_js(page, "() => document.querySelectorAll('#group-form-members .member').length === 3")
    after = _get(url + "api/trajectories")
    assert len(after) == 3
    new = next(t for t in after if t["id"] not in {s["id"] for s in stored})
    rows = member_rows(page)
    assert rows[2]["id"] == new["id"] and rows[2]["fresh"] and rows[2]["pick"] and not rows[2]["held"]
    tick(page, str(new["id"]), "m-held")
    assert [r["held"] for r in member_rows(page)] == [False, False, True]
    page.locator("#group-form").scroll_into_view_if_needed()
    card_shot(page, "group-edit-form")

    # create: the picker lists and selects the group, the group view shows its three members
    page.click("#group-form-create")
    wait_js(page, "(n) => window.__mt.state.group && window.__mt.state.group.name === n", NAME, timeout=60_000)
    wait_js(page, "() => window.__mt.groupSettled() && window.__mt.settled()", timeout=60_000)
    groups = _get(url + "api/groups")
    assert len(groups) == 1
    g = groups[0]
    assert g["name"] == NAME and g["description"] == "two double pulses and a held-out pulse"
    assert [(m["trajectory"], m["held_out"]) for m in g["members"]] == [  # type: ignore[attr-defined]
        (stored[0]["id"], False), (stored[1]["id"], False), (new["id"], True)]
    assert page.locator("#group-form").is_hidden()
    assert page.input_value("#traj-select") == f"group:{g['id']}"
    assert [o["value"] for o in group_options(page)] == [f"group:{g['id']}"]
    assert "(2 + 1 held out)" in group_options(page)[0]["text"]
    table = page.evaluate("() => [...document.querySelectorAll('#group-table tbody tr')].map((tr) => "
                          "({member: tr.dataset.member, held: tr.dataset.heldOut === '1', text: tr.textContent}))")
    assert [r["member"] for r in table] == [m["trajectory"] for m in g["members"]]  # type: ignore[attr-defined]
    assert [r["held"] for r in table] == [False, False, True] and "held out" in table[2]["text"]
    assert page.locator("#group-delete").is_visible()
    shot(page, "group-edit-created")
    page.screenshot(path=str(ARTIFACTS / "group-edit-created-top.png"))  # the first screen: card and group view

    # a name in use: the server's message next to the name, nothing stored
    open_form(page, 3)
    page.fill("#group-form-name", NAME)
    tick(page, str(stored[0]["id"]))
    page.click("#group-form-create")
    wait_js(page, "() => !document.getElementById('group-form-name-msg').hidden")
    msg = page.text_content("#group-form-name-msg") or ""
    assert "already exists" in msg and NAME in msg and "409" in msg, msg
    assert page.locator("#group-form-members-msg").is_hidden() and page.locator("#group-form").is_visible()
    page.locator("#group-form").scroll_into_view_if_needed()
    card_shot(page, "group-edit-name-in-use")
    assert len(_get(url + "api/groups")) == 1
    # every member held out: the message goes next to the members
    page.fill("#group-form-name", "only held out")
    assert page.locator("#group-form-name-msg").is_hidden()  # typing clears the old message
    tick(page, str(stored[0]["id"]), "m-held")
    page.click("#group-form-create")
    wait_js(page, "() => !document.getElementById('group-form-members-msg').hidden")
    assert "must not be held out" in (page.text_content("#group-form-members-msg") or "")
    assert len(_get(url + "api/groups")) == 1 and len(_get(url + "api/trajectories")) == 3
    page.click("#group-form-cancel")
    assert page.locator("#group-form").is_hidden()
    assert page.input_value("#traj-select") == f"group:{g['id']}"

    # delete: asked inline first; "Keep" keeps it
    page.click("#group-delete")
    assert page.locator("#group-delete-confirm").is_visible()
    assert NAME in (page.text_content("#group-delete-confirm") or "")
    page.click("#group-delete-no")
    assert page.locator("#group-delete-confirm").is_hidden() and len(_get(url + "api/groups")) == 1
    page.click("#group-delete")
    card_shot(page, "group-edit-delete-confirm")
    page.click("#group-delete-yes")
    wait_js(page, "() => window.__mt.state.group === null && document.getElementById('group-card').hidden", timeout=60_000)
    wait_js(page, "() => document.querySelectorAll('#traj-select optgroup[label=groups] option').length === 0")
    assert _get(url + "api/groups") == []
    assert {t["id"] for t in _get(url + "api/trajectories")} == {t["id"] for t in after}  # the trajectories stay
    first = page.evaluate("() => document.querySelector('#traj-select option').value")
    assert page.input_value("#traj-select") == first == str(after[0]["id"])
    wait_js(page, "(id) => window.__mt.state.traj && String(window.__mt.state.traj.id) === id", first)
    assert page.locator("#group-delete").is_hidden()
    # the two refusals asked for above are logged by Chromium as failed loads; nothing else may be
    expected = ("api/groups: Failed to load resource: the server responded with a status of 409",
                "api/groups: Failed to load resource: the server responded with a status of 422")
    problems = page.mt_log.problems()
    assert len([p for p in problems if any(e in p for e in expected)]) == 2, problems
    assert not [p for p in problems if not any(e in p for e in expected)], problems
