"""`undulate serve` end to end, in a real headless Chromium (Debian's, driven by Playwright).

Starts the real binary on a free port (`--port 0`, reading the `serving http://HOST:PORT/` line),
opens the page and uses it as a person would: the worm moves, a coupling locks the chain, a bad
value shows the command line's message, the downloaded model passes `undulate model check`, the
server survives 200 rapid slider changes, and the page's own timing (performance.now(), from
the change to the new worm drawn) is printed as the median of 20 changes. With the elastic body
the worm crawls in the world frame and leaves a track, the solve's progress shows, the medium
slider (water .. agar) changes the speed shown, and the median of 20 elastic changes is printed.

Environment: UNDULATE_BIN (default target/release/undulate), CHROMIUM (default
/usr/bin/chromium), UNDULATE_SCREENSHOTS (a folder for docs/serve*.png; default: pytest's
temporary folder).
"""

import json
import os
import statistics
import subprocess
import urllib.request
from pathlib import Path

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout
from playwright.sync_api import sync_playwright

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("UNDULATE_BIN", str(REPO / "target" / "release" / "undulate"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
TIMEOUT_MS = 60_000


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    # The server's standard error goes to a file, not an unread pipe (a full pipe would stall
    # it), and is shown when the server is found gone.
    err_path = tmp_path_factory.mktemp("serve") / "stderr.txt"
    err = open(err_path, "w")
    proc = subprocess.Popen(
        [BIN, "serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=err,
        text=True,
    )
    line = proc.stdout.readline().strip()
    assert line.startswith("serving http://127.0.0.1:"), (line, err_path.read_text())
    url = line.split(" ", 1)[1]
    yield {"url": url, "proc": proc, "stderr": err_path}
    proc.terminate()
    proc.wait(timeout=10)
    err.close()


def alive(server):
    """Fails with the server's exit status and standard error if it has gone."""
    code = server["proc"].poll()
    assert code is None, f"the server exited ({code}): {server['stderr'].read_text()}"


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture()
def page(browser, server):
    alive(server)
    # bypass_csp: the page allows no eval; the test's own probes (wait_for_function) need it.
    ctx = browser.new_context(viewport={"width": 1500, "height": 1250}, accept_downloads=True, bypass_csp=True)
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server["url"])
    pg.wait_for_function("document.body.dataset.drawnGeneration !== undefined", timeout=TIMEOUT_MS)
    yield pg
    assert errors == [], errors
    ctx.close()


def screenshots(tmp_path):
    d = Path(os.environ.get("UNDULATE_SCREENSHOTS", tmp_path))
    d.mkdir(parents=True, exist_ok=True)
    return d


def settle(page, timeout=TIMEOUT_MS):
    """Waits until the newest request's result is drawn and no request is in flight."""
    page.wait_for_function(
        "window.undulate.state.answered === window.undulate.state.gen"
        " && document.body.dataset.drawnGeneration === String(window.undulate.state.gen)"
        " && document.body.dataset.metricsGeneration === String(window.undulate.state.gen)",
        timeout=timeout,
    )


def set_number(page, key, value):
    box = page.locator(f'#sliders input[type=number][name="{key}"]')
    box.fill(str(value))
    box.dispatch_event("change")


def metric(page, key):
    return page.locator(f'[data-metric="{key}"]').first.text_content()


def still_serving(server):
    with urllib.request.urlopen(server["url"] + "api/model", timeout=30) as r:
        assert r.status == 200
        return json.load(r)


def test_the_worm_is_drawn_and_moves(page, tmp_path):
    canvas = page.locator("#worm")
    assert canvas.is_visible()
    first = page.evaluate("document.querySelector('#worm').toDataURL()")
    page.wait_for_timeout(400)
    second = page.evaluate("document.querySelector('#worm').toDataURL()")
    assert first != second, "the worm canvas did not change between two frames"
    # Pause and scrub: the frame stays where it was put.
    page.click("#play")
    page.evaluate("""() => {
      const s = document.querySelector('#scrub');
      s.value = '10';
      s.dispatchEvent(new Event('input'));
    }""")
    page.wait_for_timeout(200)
    a = page.evaluate("document.querySelector('#worm').toDataURL()")
    page.wait_for_timeout(200)
    assert a == page.evaluate("document.querySelector('#worm').toDataURL()")
    page.click("#play")
    # Every control is an input named by its model key.
    for key in ["coupling.gap", "coupling.head_inhibition", "coupling.body_inhibition", "coupling.drive",
                "neurons.head.alpha", "neurons.body.alpha", "network.pairs", "body.kappa",
                "muscles.sigma", "simulation.t_end"]:
        assert page.locator(f'input[type=range][name="{key}"]').count() == 1
        assert page.locator(f'input[type=number][name="{key}"]').count() == 1
    assert page.locator('#sliders select[name="body.mechanics"]').input_value() == "kinematic"
    assert page.locator('input[type=range][name="environment.medium"]').count() == 1
    assert float(metric(page, "period")) == pytest.approx(37.7, abs=0.3)
    page.screenshot(path=str(screenshots(tmp_path) / "serve.png"), full_page=True)


def test_a_stronger_gap_locks_every_pair(page):
    set_number(page, "coupling.gap", 0.05)
    settle(page)
    assert metric(page, "all_locked") == "no"
    set_number(page, "coupling.gap", 0.07)
    settle(page)
    assert metric(page, "all_locked") == "yes"
    assert page.locator('input[type=range][name="coupling.gap"]').input_value() == "0.07"


def test_an_invalid_value_shows_the_clis_message_and_keeps_the_last_result(page):
    alert = page.locator('[role="alert"]')
    assert alert.is_hidden()
    period = metric(page, "period")
    set_number(page, "muscles.sigma", -1)
    alert.wait_for(state="visible", timeout=TIMEOUT_MS)
    cli = subprocess.run([BIN, "analyze", "--set", "muscles.sigma=-1"], capture_output=True, text=True)
    assert cli.returncode != 0
    assert alert.text_content() in cli.stderr, (alert.text_content(), cli.stderr)
    assert "muscles.sigma" in alert.text_content()
    assert metric(page, "period") == period  # the last good result stays
    # An unknown key in the editor: the same, with the editor's line.
    page.click("#editor-box summary")
    page.fill("#toml-editor", "[coupling]\ngap = 0.07\nwhat = 1\n")
    page.click("#apply-toml")
    page.wait_for_function(
        "document.querySelector('[role=alert]').textContent.includes('unknown key `coupling.what`')",
        timeout=TIMEOUT_MS,
    )
    set_number(page, "muscles.sigma", 4)  # the editor's bad text is still the model: still refused
    page.click("#reset")
    settle(page)
    assert alert.is_hidden()


def test_the_downloaded_toml_passes_model_check(page, tmp_path):
    set_number(page, "coupling.gap", 0.065)
    settle(page)
    with page.expect_download(timeout=TIMEOUT_MS) as d:
        page.click('button[data-export="toml"]')
    path = tmp_path / "model.toml"
    d.value.save_as(path)
    text = path.read_text()
    assert "gap = 0.065" in text
    r = subprocess.run([BIN, "model", "check", str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_200_rapid_slider_changes_and_still_serving(page, server):
    page.evaluate(
        """async () => {
          const r = document.querySelector('#sliders input[type=range][name="coupling.gap"]');
          for (let i = 0; i < 200; i++) {
            r.value = String(0.04 + 0.0002 * i);
            r.dispatchEvent(new Event('input'));
            await new Promise((ok) => setTimeout(ok, 3));
          }
        }"""
    )
    # Waits up to 180 s in short steps, so that a server gone is reported as such at once.
    for _ in range(36):
        try:
            settle(page, timeout=5_000)
            break
        except PlaywrightTimeout:
            alive(server)
    else:
        settle(page, timeout=1)
    s = page.evaluate("({gen: window.undulate.state.gen, answered: window.undulate.state.answered})")
    assert s["answered"] == s["gen"]
    assert page.locator('[role="alert"]').is_hidden()
    # The last change is the one drawn.
    last = page.locator('#sliders input[type=range][name="coupling.gap"]').input_value()
    assert page.locator('#source').text_content().endswith(f"coupling.gap={last}")
    assert still_serving(server)["source"] == "<default model>"
    assert server["proc"].poll() is None


def test_median_latency_of_20_changes(page):
    latencies = []
    for i in range(20):
        gap = 0.05 + 0.001 * (i % 10)
        page.evaluate(
            """(v) => {
              const r = document.querySelector('#sliders input[type=range][name="coupling.gap"]');
              r.value = String(v);
              r.dispatchEvent(new Event('input'));
            }""",
            gap,
        )
        settle(page)
        latencies.append(float(page.evaluate("document.body.dataset.latencyMs")))
    med = statistics.median(latencies)
    print(f"\nslider change -> new worm drawn: median {med:.1f} ms over 20 changes "
          f"(min {min(latencies):.1f}, max {max(latencies):.1f})")


def test_a_sweep_runs_with_progress_and_a_cell_loads_its_model(page, tmp_path):
    page.select_option('#sweep-form [name=x_key]', "coupling.gap")
    page.fill('#sweep-form [name=x_from]', "0.03")
    page.fill('#sweep-form [name=x_to]', "0.09")
    page.fill('#sweep-form [name=x_n]', "4")
    page.select_option('#sweep-form [name=y_key]', "coupling.head_inhibition")
    page.fill('#sweep-form [name=y_from]', "-0.1")
    page.fill('#sweep-form [name=y_to]', "-0.3")
    page.fill('#sweep-form [name=y_n]', "3")
    page.click("#sweep-run")
    page.wait_for_function(
        "document.querySelector('#sweep-status').textContent.includes('runs in')", timeout=120_000
    )
    assert page.locator("#sweep-progress").evaluate("p => p.value === p.max && p.max === 12")
    page.locator("#sweep-plot").wait_for(state="visible")
    page.locator("#sweep").screenshot(path=str(screenshots(tmp_path) / "serve-sweep.png"))
    before = page.evaluate("window.undulate.state.gen")
    box = page.locator("#heatmap").bounding_box()
    page.mouse.click(box["x"] + box["width"] - 20, box["y"] + 20)  # top right: the largest x and y
    page.wait_for_function(f"window.undulate.state.gen > {before}")
    settle(page)
    assert page.locator('#sliders input[type=number][name="coupling.gap"]').input_value() == "0.09"
    assert page.locator('#sliders input[type=number][name="coupling.head_inhibition"]').input_value() == "-0.1"


def raw_request(url, path, method="GET", headers=None, body=None):
    """(status, body) of one request with exactly these headers (urllib would add its own Host)."""
    import http.client
    from urllib.parse import urlsplit

    u = urlsplit(url)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
    c.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
    for k, v in (headers or {}).items():
        c.putheader(k, v)
    data = body.encode() if body is not None else None
    if data is not None:
        c.putheader("Content-Length", str(len(data)))
    c.endheaders(data)
    r = c.getresponse()
    out = (r.status, r.read())
    c.close()
    return out


def test_the_door_refuses_foreign_hosts_origins_and_plain_text(server):
    url = server["url"]
    host = url.split("//", 1)[1].rstrip("/")
    body = json.dumps({"set": {"network.pairs": 2, "simulation.t_end": 2, "simulation.samples": 50}})
    status, text = raw_request(url, "/api/model", headers={"Host": "evil.example"})
    assert status == 403 and b"Host" in text, text
    status, text = raw_request(url, "/api/simulate", "POST",
                               {"Host": host, "Content-Type": "text/plain"}, body)
    assert status == 415, text
    status, text = raw_request(url, "/api/simulate", "POST",
                               {"Host": host, "Content-Type": "application/json",
                                "Origin": "http://evil.example"}, body)
    assert status == 403 and b"Origin" in text, text
    status, _ = raw_request(url, "/api/simulate", "POST",
                            {"Host": host, "Content-Type": "application/json",
                             "Origin": f"http://{host}"}, body)
    assert status == 200
    alive(server)


@pytest.fixture(scope="module")
def token_server(tmp_path_factory):
    err_path = tmp_path_factory.mktemp("serve-token") / "stderr.txt"
    err = open(err_path, "w")
    proc = subprocess.Popen(
        [BIN, "serve", "--port", "0", "--token", "e2e-token-42"],
        stdout=subprocess.PIPE,
        stderr=err,
        text=True,
    )
    line = proc.stdout.readline().strip()
    assert line.startswith("serving http://127.0.0.1:") and line.endswith("/?token=e2e-token-42"), (
        line, err_path.read_text())
    url = line.split(" ", 1)[1]
    yield {"url": url, "base": url.split("?", 1)[0], "proc": proc, "stderr": err_path}
    proc.terminate()
    proc.wait(timeout=10)
    err.close()


def test_with_a_token_the_page_works_from_the_printed_url_and_nothing_without_it(browser, token_server):
    base = token_server["base"]
    for path in ["/", "/api/model", "/assets/app.js"]:
        status, _ = raw_request(base, path, headers={"Host": base.split("//", 1)[1].rstrip("/")})
        assert status == 401, path
    # The printed URL: the page, its assets and its API requests all carry the token's cookie.
    ctx = browser.new_context(viewport={"width": 1500, "height": 1250}, bypass_csp=True)
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(token_server["url"])
    pg.wait_for_function("document.body.dataset.drawnGeneration !== undefined", timeout=TIMEOUT_MS)
    settle(pg)
    assert float(metric(pg, "period")) == pytest.approx(37.7, abs=0.3)
    set_number(pg, "coupling.gap", 0.06)
    settle(pg)
    assert errors == [], errors
    ctx.close()
    # A page opened without the token gets nothing.
    ctx = browser.new_context()
    pg = ctx.new_page()
    resp = pg.goto(base)
    assert resp.status == 401
    ctx.close()
    assert token_server["proc"].poll() is None, token_server["stderr"].read_text()


ELASTIC_TIMEOUT_MS = 180_000

# The track's colour (draw.js TRACK): nothing else on the worm canvas is drawn in it.
TRACK_PIXELS = """() => {
  const c = document.querySelector('#worm');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let p = 0; p < d.length; p += 4) if (d[p] === 40 && d[p + 1] === 110 && d[p + 2] === 200) n++;
  return n;
}"""


def show_last_frame(page):
    """Pauses the animation on its last frame (the whole track drawn)."""
    if page.locator("#play").text_content() == "Pause":
        page.click("#play")
    page.evaluate("""() => {
      const s = document.querySelector('#scrub');
      s.value = s.max;
      s.dispatchEvent(new Event('input'));
    }""")


def slide(page, key, value):
    page.evaluate(
        """([k, v]) => {
          const r = document.querySelector(`#sliders input[type=range][name="${k}"]`);
          r.value = String(v);
          r.dispatchEvent(new Event('input'));
        }""",
        [key, value],
    )


def test_the_elastic_body_crawls_leaves_a_track_and_the_medium_changes_its_speed(page, tmp_path):
    # The kinematic body: its own frame, no track, no locomotion.
    show_last_frame(page)
    assert page.evaluate(TRACK_PIXELS) == 0
    page.click("#play")
    page.select_option('#sliders select[name="body.mechanics"]', "elastic")
    set_number(page, "environment.medium", 1)
    settle(page, timeout=ELASTIC_TIMEOUT_MS)
    gen = page.evaluate("window.undulate.state.gen")
    # The closed-loop solve streamed its progress to the page's bar.
    assert page.evaluate("document.body.dataset.progressGeneration") == str(gen)
    assert page.locator("#solve-progress").is_hidden()
    assert page.evaluate("window.undulate.state.result.drawing.world") is True
    agar = float(metric(page, "locomotion.speed_mm_per_s"))
    assert float(metric(page, "body_wave.frequency_hz")) > 0
    float(metric(page, "body_wave.wavelength_body_lengths"))
    float(metric(page, "locomotion.speed_body_lengths_per_cycle"))
    speed_row = page.locator("#locomotion tbody tr").first
    assert speed_row.locator(".crawling").text_content() == "0.1 – 0.3"
    # The canvas shows the track the centre left.
    show_last_frame(page)
    page.wait_for_timeout(100)
    assert page.evaluate(TRACK_PIXELS) > 50
    page.locator("#view").screenshot(path=str(screenshots(tmp_path) / "serve-elastic.png"))
    page.click("#play")
    # The medium slider to water: the speed shown changes (a swimmer slips).
    slide(page, "environment.medium", 0)
    settle(page, timeout=ELASTIC_TIMEOUT_MS)
    water = float(metric(page, "locomotion.speed_mm_per_s"))
    assert water != agar
    assert agar > 2 * water, (agar, water)
    assert page.locator('[role="alert"]').is_hidden()


def test_median_latency_of_20_elastic_changes(page):
    page.select_option('#sliders select[name="body.mechanics"]', "elastic")
    settle(page, timeout=ELASTIC_TIMEOUT_MS)
    latencies = []
    for i in range(20):
        slide(page, "environment.medium", round(0.5 + 0.025 * i, 3))
        settle(page, timeout=ELASTIC_TIMEOUT_MS)
        assert page.evaluate("window.undulate.state.result.drawing.world") is True
        latencies.append(float(page.evaluate("document.body.dataset.latencyMs")))
    med = statistics.median(latencies)
    print(f"\nelastic change -> new worm drawn: median {med:.1f} ms over 20 changes "
          f"(min {min(latencies):.1f}, max {max(latencies):.1f})")
