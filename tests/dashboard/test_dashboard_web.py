"""The dashboard in a real headless Chromium (Debian's, driven by playwright, as the calibration
page's tests do), served by `python -m services.dashboard` over a real router beside a real
match: the simulator (the firmware's host build behind a pty per robot, its camera rendering),
vision on its frames, our robot's gateway and strategy, and the fieldmap. The page shows the
feed, the robots where the world puts them, the strategy's state and its field map; a stopped
gateway is shown stale within 2 s and live again after its restart; the e-stop button stops
the robot in the simulator, and its release hands it back."""
from __future__ import annotations

import math
import signal
import time

from schemas import keys
from schemas.messages import SimControl, now_ns
from tests.conftest import free_port, post_json, wait_for, wait_port
from venus import bus
from venus.fieldmap.grid import FIELD_STATES

OURS = "yellow-green"
STILL = ("yellow-pink", "blue-green", "blue-pink")  # no gateway: their boards hold them still

# Where the page draws each robot, in pitch metres: the centre of its plate's circle on the
# screen, through the pitch outline's box on the screen.
DRAWN = """() => {
  const box = document.getElementById('pitch-outline').getBoundingClientRect();
  const s = window.venusDashboard.view.state, p = s.pitch, out = {};
  for (const g of document.querySelectorAll('#robots .robot')) {
    const c = g.querySelector('circle.plate').getBoundingClientRect();
    const cx = c.left + c.width / 2, cy = c.top + c.height / 2;
    out[g.id.slice(6)] = [-p.half_length + (cx - box.left) / box.width * 2 * p.half_length,
                          p.half_width - (cy - box.top) / box.height * 2 * p.half_width,
                          Number(g.dataset.x), Number(g.dataset.y)];  // and where the page's world has it
  }
  return out;
}"""

# The field map's canvas: how many sampled cells have the colour of their potential (arrows,
# robots and the pitch line are drawn over some), and how many colours it shows.
MAP_PIXELS = """() => {
  const c = document.getElementById('fieldmap'), m = window.venusDashboard.view.map;
  const g = c.getContext('2d'), [lo, hi] = window.venusDashboard.mapScale(m.u), S = c.width / m.cols;
  let same = 0, n = 0; const colours = new Set();
  for (let i = 1; i < m.rows; i += 7) for (let j = 2; j < m.cols; j += 7) {
    const d = g.getImageData(Math.floor((j + 0.5) * S), Math.floor((m.rows - 1 - i + 0.5) * S), 1, 1).data;
    const want = window.venusDashboard.colourOf(m.u[i * m.cols + j], lo, hi);
    n++; if (d[0] === want[0] && d[1] === want[1] && d[2] === want[2]) same++;
    colours.add(d.slice(0, 3).join());
  }
  return {same, n, colours: colours.size};
}"""


def ours(truth):
    return next(r for r in truth.robots if r.robot_id == OURS)


def fetch(control, truth, xy) -> None:
    """The ball placed at xy, for our robot to fetch."""
    def placed() -> bool:
        control.put(SimControl(stamp_ns=now_ns(), action="place_ball", x=xy[0], y=xy[1]))
        t = truth.wait(1.0)
        return t is not None and math.dist((t.ball.x, t.ball.y), xy) < 0.05

    wait_for(placed, 20, period_s=0.5)


def gateway(procs, router, ports):
    return procs.python("-m", "services.arduino_gateway", "--robot", OURS, "--port", str(ports / OURS),
                        "--log-level", "WARNING", *router.argv())


def test_the_dashboard_shows_a_live_match_greys_what_stops_and_its_estop_stops_the_robot(browser, router, procs,
                                                                                            tmp_path):
    ports = tmp_path / "ports"
    procs.python("-m", "services.sim", "--start", "--firmware", "host", "--link-dir", str(ports), *router.argv())
    procs.python("-m", "services.vision", "--source", "zenoh", "--pitch", "0", *router.argv())
    gw = gateway(procs, router, ports)
    procs.python("-m", "services.strategy", "--robot", OURS, "--input", "truth", "--log-level", "WARNING",
                 *router.argv())
    procs.python("-m", "services.fieldmap", "--robots", OURS, "--input", "truth", "--log-level", "WARNING",
                 *router.argv())
    port = free_port()
    dash = procs.python("-m", "services.dashboard", "--port", str(port), *router.argv())
    wait_port(port, 30)
    base = f"http://127.0.0.1:{port}"

    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        world = node.latest(keys.WORLD)
        truth = node.latest(keys.TRUTH)
        status = node.latest(keys.ROBOT_STATUS, robot=OURS)
        strategy = node.latest(keys.STRATEGY_STATUS, robot=OURS)
        referee = node.latest(keys.REFEREE)
        control = node.publisher(keys.SIM_CONTROL)
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(base + "/")

        # the feed, live
        page.wait_for_function("document.getElementById('feed').naturalWidth === 640", timeout=60000)
        n = int(page.get_attribute("#feed", "data-n"))
        page.wait_for_function(f"Number(document.getElementById('feed').dataset.n) > {n + 5}", timeout=10000)
        assert "640x480" in page.inner_text("#feed-age")

        # our robot in play, driven by its strategy through its gateway
        wait_for(lambda: (r := referee.poll()) is not None and r.phase == "play", 40)
        wait_for(lambda: (s := status.poll()) is not None and s.link_up and s.source_in_control == f"strategy-{OURS}",
                 40)
        wait_for(lambda: world.poll() is not None and len(world.msg.robots) == 4, 20)

        # the robots where the world puts them (those standing still: to a centimetre)
        def drawn_right() -> bool:
            drawn = page.evaluate(DRAWN)
            w = {r.robot_id: r for r in world.poll().robots}
            return set(drawn) == set(w) and all(math.dist(drawn[r][:2], (w[r].x, w[r].y)) < 0.01 for r in STILL)

        wait_for(drawn_right, 10, period_s=0.2)
        for rid, (x, y, wx, wy) in page.evaluate(DRAWN).items():  # every robot, the moving one too
            assert math.dist((x, y), (wx, wy)) < 0.005, rid

        # the strategy's state, as the strategy says it
        wait_for(lambda: page.locator(f"#strategies tr[data-key='{OURS}'] td.state").count() == 1
                 and page.locator(f"#strategies tr[data-key='{OURS}'] td.state").inner_text()
                 == strategy.poll().state, 10, period_s=0.1)

        # its field map on the page, the state it was made for named
        page.wait_for_function("(() => { const c = document.getElementById('fieldmap');"
                               f" return c.dataset.robot === '{OURS}' && Number(c.dataset.cells) > 10000; }})()",
                               timeout=30000)
        shown = page.evaluate("() => window.venusDashboard.view.map.state")
        assert shown in FIELD_STATES and page.inner_text("#map-state") == shown
        pixels = page.evaluate(MAP_PIXELS)
        assert pixels["same"] >= 0.7 * pixels["n"] and pixels["colours"] > 20, pixels
        assert control.wait_matched(10)

        # the gateway stops: greyed within 2 s, its service gone; live again after a restart
        row = page.locator(f"#gateways tr[data-key='{OURS}']")
        assert "stale" not in (row.get_attribute("class") or "")
        gw.send_signal(signal.SIGTERM)
        gw.wait(10)
        stopped = time.monotonic()
        page.wait_for_function(f"document.querySelector(\"#gateways tr[data-key='{OURS}']\").className"
                               ".includes('stale')", timeout=5000)
        assert time.monotonic() - stopped < 2.0
        assert "stale" in row.locator("td").nth(10).inner_text()
        svc = page.locator(f"#services tr[data-service='arduino_gateway'][data-instance='{OURS}']")
        page.wait_for_function(f"(() => {{ const r = document.querySelector(\"#services tr[data-service="
                               f"'arduino_gateway'][data-instance='{OURS}']\"); return r && r.dataset.alive === 'gone'; }})()",
                               timeout=5000)
        assert "gone" in svc.inner_text()
        gw = gateway(procs, router, ports)
        page.wait_for_function(f"!document.querySelector(\"#gateways tr[data-key='{OURS}']\").className"
                               ".includes('stale')", timeout=30000)
        page.wait_for_function(f"document.querySelector(\"#services tr[data-service='arduino_gateway']"
                               f"[data-instance='{OURS}']\").dataset.alive === 'alive'", timeout=10000)
        wait_for(lambda: (s := status.poll()) is not None and s.link_up and s.source_in_control == f"strategy-{OURS}",
                 30)

        # the e-stop: our robot, driving to the ball, stops in the simulator, and the page says so
        def moving(t) -> bool:
            return t is not None and math.hypot(ours(t).vx, ours(t).vy) > 0.05

        fetch(control, truth, (-0.9, -0.6))
        wait_for(lambda: moving(truth.wait(0.5)), 20)
        button = row.locator("button.estop")
        assert button.inner_text() == "E-STOP"
        button.click()
        wait_for(lambda: (s := status.poll()).source_in_control.startswith("dashboard-estop")
                 and "e-stop" in s.control_reason, 5)
        pressed = time.monotonic()

        def still() -> bool:
            t = truth.wait(0.5)
            return t is not None and math.hypot(ours(t).vx, ours(t).vy) < 0.01 and abs(ours(t).omega) < 0.05

        wait_for(still, 3)
        assert time.monotonic() - pressed < 3.0
        page.wait_for_function(f"document.querySelector(\"#gateways tr[data-key='{OURS}'] .estop-note\")"
                               ".textContent.includes('obeyed')", timeout=5000)
        assert "priority 100" in row.inner_text() and button.inner_text() == "RELEASE"
        time.sleep(1.0)  # it stays stopped while engaged, whatever the strategy sends
        assert still() and status.poll().source_in_control.startswith("dashboard-estop")
        assert all(p == 0 for p in status.poll().motor_powers)
        button.click()  # released: the strategy drives again
        wait_for(lambda: status.poll().source_in_control == f"strategy-{OURS}", 5)
        fetch(control, truth, (0.9, 0.6))
        wait_for(lambda: moving(truth.wait(0.5)), 20)
        page.wait_for_function(f"document.querySelector(\"#gateways tr[data-key='{OURS}'] button\").textContent"
                               " === 'E-STOP'", timeout=5000)

        # read-only: nothing else on the page changes the match; a bad e-stop request says why
        assert post_json(base + "/api/estop", {"robot": "red-green", "engage": True})[0] == 400
        assert post_json(base + "/api/estop", {"robot": OURS, "engage": "yes"})[0] == 400
        page.screenshot(path=str(tmp_path / "dashboard.png"), full_page=True)
        assert not errors, errors
        assert dash.poll() is None
        page.close()
