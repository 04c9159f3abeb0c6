"""The browser view in a real browser: Playwright drives Debian's Chromium (teleor.view.chromium;
in CI a missing Chromium is a failure, tests/needs.py).

A recorded trace: the page's fold is the server's (fold.js against fold.py), and the time
slider shows the holders teleor plot shows at that time; jumping to the next wait.  A
trace with a bad line: the line is named, the rest shown.  The live demo (`teleor run
--web`): three tasks, the holder of `shared` changing, a malformed control request
refused on the page, a page that disconnects, a task killed from the page.  A page whose
script stalls is caught up by a snapshot."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any, Iterator

import pytest

from teleor.plot import timeline
from teleor.view import chromium
from teleor.view.fold import Fold
from teleor.view.hub import Hub
from teleor.view.server import ViewServer
from teleor.view.tracefile import read_trace
from tests.conftest import ROOT
from tests.needs import needs


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    needs(chromium.missing() is None, str(chromium.missing()))
    with chromium.browser() as ctx:
        yield ctx


@pytest.fixture(scope="module")
def demo_events() -> list[dict[str, Any]]:
    """The demo's first 14 simulated seconds, with a disturbance."""
    from sim2d.scenarios import DEMO
    from sim2d.world import World
    from tests.sim.helpers import program, run_in
    _s, events, _r = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                            disturb=("6: move 7 to shared",), max_time=14, until_done=False)
    return json.loads(json.dumps(events))


def serve(events: list[dict[str, Any]], problems: Any = ()) -> tuple[ViewServer, str]:
    hub = Hub("trace", {"title": "demo"}, problems=problems)
    hub.publish_all(events)
    hub.end()
    server = ViewServer(hub)
    return server, server.start()


def open_page(browser: Any, url: str) -> Any:
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.errors = errors
    return page


def holders(page: Any) -> dict[str, str | None]:
    return page.evaluate("""() => Object.fromEntries([...document.querySelectorAll(
        '#resources tr')].map(tr => [tr.dataset.resource,
        tr.querySelector('.holder') ? tr.querySelector('.holder').textContent : null]))""")


def slide_to(page: Any, t: float) -> None:
    drawn = page.evaluate("window.teleorView.drawn")
    page.eval_on_selector("#slider", "(e, t) => { e.value = t; e.dispatchEvent(new Event('input')); }", t)
    page.wait_for_function(f"window.teleorView.drawn > {drawn}")


def test_the_slider_shows_the_holders_teleor_plot_shows(browser: Any,
                                                        demo_events: list[dict[str, Any]]) -> None:
    server, url = serve(demo_events)
    try:
        page = open_page(browser, url)
        page.wait_for_function("window.teleorView.loaded && window.teleorView.drawn > 0")
        # the page's fold is the server's, event for event
        whole = Fold().apply_all(demo_events)
        assert json.loads(page.evaluate("JSON.stringify(window.teleorView.timeline())")) == \
            json.loads(json.dumps(whole.timeline()))
        assert page.locator(".task").count() == 3
        tl = timeline(demo_events)
        arbiter = sorted({e["time"] for e in demo_events if e["event"] == "arbiter"})
        times = [arbiter[0], arbiter[len(arbiter) // 3], 6.0,
                 *[(a + b) / 2 for a, b in zip(arbiter[::40], arbiter[1::40])]][:14]
        for t in times:
            slide_to(page, t)
            expect = {}
            for r, lane in tl.resources.items():
                seg = tl.value_at(lane, t)
                expect[r] = seg.value if seg is not None else None
            assert holders(page) == expect, t
            last = max(i for i, e in enumerate(demo_events) if e["time"] <= t)
            upto = Fold().apply_all(demo_events[:last + 1])
            assert json.loads(page.evaluate(f"JSON.stringify(window.teleorView.stateAt({t}))")) \
                == json.loads(json.dumps(upto.state())), t
        # jump to the next wait from the start: the first time a task's lane waits
        slide_to(page, tl.start)
        page.select_option("#jump-kind", "wait")
        page.click("#next")
        page.wait_for_function(f"window.teleorView.at > {tl.start}")
        first_wait = min(s.start for lane in tl.lanes.values() for s in lane
                         if s.value == "waiting" and s.start > tl.start + 1e-9)
        assert page.evaluate("window.teleorView.at") == pytest.approx(first_wait)
        assert "waiting" in page.locator(".task .status").all_inner_texts()[1] + \
            " ".join(page.locator(".task .status").all_inner_texts())
        assert page.errors == []
        page.close()
    finally:
        server.stop()


def test_a_trace_with_a_bad_line_is_shown_with_the_line_named(
        browser: Any, demo_events: list[dict[str, Any]]) -> None:
    lines = [json.dumps(e) for e in demo_events[:400]]
    lines.insert(2, '{"event": "round", "time": 0.1, "task": 7}')
    lines.insert(5, "this is not JSON")
    events, bad = read_trace("\n".join(lines))
    server, url = serve(events, bad)
    try:
        page = open_page(browser, url)
        page.wait_for_function("window.teleorView.loaded && window.teleorView.drawn > 0")
        text = page.inner_text("#problems")
        assert "2 lines of the trace could not be read" in text
        assert "line 3: this `round` event's fields" in text and "line 6: not JSON" in text
        assert page.locator(".task").count() == 3          # the rest is shown
        assert page.errors == []
        page.close()
    finally:
        server.stop()


def _start_run(*extra: str) -> tuple[subprocess.Popen[str], str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "teleor", "run", str(ROOT / "examples" / "towers_two_arm.tr"),
         "--world", "two-arm", "--scenario", "demo", "--web", "127.0.0.1:0", "--quiet",
         *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert "the live view of the run is at http://" in line, line
    return proc, line.split(" at ", 1)[1].split()[0]


@pytest.mark.slow
def test_the_live_demo(browser: Any) -> None:
    """`teleor run --web --web-control`: the demo's three tasks, the holder of `shared`
    changing, the world paused from the page, refusals on the page, a page that goes
    away, a task killed from the page.  (The world waits for the page, --web-wait, and is
    paused while the page is looked at, so a slow machine changes nothing.)"""
    proc, url = _start_run("--web-control", "--web-wait", "--speed", "3", "--web-linger", "0")
    try:
        page = open_page(browser, url)
        page.wait_for_function("document.querySelectorAll('.task').length === 3")
        calls = page.locator(".task .call").all_inner_texts()
        assert calls == ["makeTower(arm1, [1, 2, 3], table1)", "makeTower(arm2, [7, 4, 5, 6], table2)",
                         "makeTower(arm1, [8, 9], table1)"]
        seen: list[str | None] = []
        end = time.monotonic() + 30
        while time.monotonic() < end and len({h for h in seen if h}) < 2:
            h = holders(page).get("shared")
            if not seen or h != seen[-1]:
                seen.append(h)
            time.sleep(0.05)
        assert len({h for h in seen if h}) >= 2, seen          # shared changed hands
        page.click("#pause")
        page.wait_for_selector("#resume:not(.hidden)")
        assert "the world is paused" in page.inner_text("#replies")
        # malformed control requests are refused, with the reason on the page
        page.evaluate("window.teleorView.sendRaw('{oops')")
        page.wait_for_function("document.querySelectorAll('#replies li.refused').length >= 1")
        assert "not JSON" in page.inner_text("#replies")
        page.fill("#start-task", "makeTower(arm1,")
        page.click("#start-form button")
        page.wait_for_function("document.querySelectorAll('#replies li.refused').length >= 2")
        assert "refused:" in page.locator("#replies li").first.inner_text()
        # a second page that goes away abruptly: the first is still served
        other = open_page(browser, url)
        other.wait_for_function("window.teleorView.snapshots > 0")
        other.close()
        # kill task2 from its card
        page.click(".task[data-task='task2'] button.kill")
        page.wait_for_function(
            "document.querySelector(\".task[data-task='task2'] .status\").textContent === 'killed'")
        assert "killed task2" in page.inner_text("#replies")
        batches = page.evaluate("window.teleorView.batches")
        page.click("#resume")
        page.wait_for_function(f"window.teleorView.batches > {batches + 3}")
        assert page.errors == []
        out, _ = proc.communicate(timeout=120)
        assert "task2: killed at" in out
        page.close()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(10)


def test_a_page_whose_script_stalls_is_caught_up_by_a_snapshot(browser: Any) -> None:
    hub = Hub("live", {"title": "stall"})
    server = ViewServer(hub)
    url = server.start()
    stop = threading.Event()

    def publish() -> None:
        i = 0
        while not stop.is_set():
            i += 1
            holder, other = ("t1", "t2") if i % 2 else ("t2", "t1")
            hub.publish({"event": "round", "update": i, "time": i / 50, "task": f"go({holder})",
                         "task_name": holder, "stack": [{"call": f"go({holder})", "rule": 2,
                                                         "bindings": {"N": str(i)}, "new": True}],
                         "actions": [], "controls": [], "error": None})
            hub.publish({"event": "arbiter", "update": i, "time": i / 50, "tasks": {
                holder: {"status": "running", "holds": ["arm"], "need": ["arm"], "order": 0},
                other: {"status": "waiting", "holds": [], "need": ["arm"], "order": 1}},
                "steps": {}, "sequence": [], "failed": {}})
            time.sleep(0.004)
    t = threading.Thread(target=publish)
    try:
        page = open_page(browser, url)
        page.wait_for_function("window.teleorView.snapshots > 0")
        t.start()
        time.sleep(0.3)
        page.evaluate("() => { const t = Date.now(); while (Date.now() - t < 2500) {} }")
        page.wait_for_function("window.teleorView.snapshots >= 2", timeout=10000)
        stop.set()
        t.join()
        n = hub.state()["events"]
        page.wait_for_function(f"window.teleorView.fold.count === {n}", timeout=10000)
        assert json.loads(page.evaluate("JSON.stringify(window.teleorView.stateAt(null))")) == \
            json.loads(json.dumps(hub.state()["state"]))
        assert page.errors == []
        page.close()
    finally:
        stop.set()
        if t.is_alive():
            t.join()
        server.stop()
