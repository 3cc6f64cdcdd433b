"""rc-docs-pictures: the top README's two pictures, remade from a run of the simulated robot.

    rc-docs-pictures [--out DIR] [--seconds N] [--keep DIR]

Runs the main job's robot (deploy/sim/robot.yaml: the simulator, its three cameras, laserrgbd, the navigator,
the mission and sim-viewer) under a supervisor of its own, on free loopback ports (the same file with
overrides: another router endpoint and viewer port, the calibration panel left out), so it never meets a
main job already running. sim-viewer's page is loaded in headless Chromium (software WebGL) from a 3/4 view
above the arena as soon as it is served; once every component is alive and the robot has run N s, the first
screenshot that shows the world, the robot, the people, every camera's points and the fused scan is kept
(``DIR/viewer.png``, the window's 1280 x 720 whatever the load: a picture over 300 kB gets coarser colours, never
a smaller size); then the robot is stopped, and its simulator writes its top-down picture of the run,
copied to ``DIR/run.png``. ``bash docs/build`` runs it with ``--out docs``. Exit status: 0 done, 1 the run or
the screenshot failed (the logs are kept and named), 2 a bad command line, no browser (Debian's
/usr/bin/chromium and the playwright package) or no viewer extra, 130 interrupted (the robot stopped).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import cv2
import numpy as np

from rclaser.components.lib import scene3d
from rclaser.components.lib.extras import require_or_exit
from rclaser.components.lib.world.conf import robot_of, world_of
from rclaser.components.runtime.component_conf import config_of
from rclaser.components.runtime.conf import Entry
from rclaser.components.runtime.deployment import (
    Deployment,
    DeploymentError,
    check_deployment,
    load_deployment,
    worker_class,
)
from rclaser.components.runtime.session import SessionError, open_session

from ..bus import discover
from ..deploy.secure import tool_session_config
from ..deploy.supervisor import Supervisor
from .scene_shot import CHROMIUM, CHROMIUM_ARGS, PANEL_LEFT_JS, browser_missing, screenshot_until, shows_the_run

PROG = "rc-docs-pictures"
ROOT = Path(__file__).resolve().parents[2]
#: the main job's robot, the one the pictures show
ROBOT = ROOT / "deploy" / "sim" / "robot.yaml"
#: how long the robot runs before the shot by default, s: past the simulator's goal timeout (GoalTimeout, 120 s),
#: so that its picture of the run shows a goal's outcome
DEFAULT_SECONDS = 130.0
#: the viewer's window, CSS px at one device pixel each: the picture's size, whatever the machine or its load
WINDOW = {"width": 1280, "height": 720}
DEVICE_SCALE = 1
#: a picture larger than this is written with coarser colours, never smaller (the README's pictures stay light)
MAX_BYTES = 300_000
#: the most low bits of each colour channel dropped to fit MAX_BYTES (4: 16 levels a channel, a third fewer bytes)
MAX_DROPPED_BITS = 4
#: viser's toasts (e.g. "Software WebGL rendering detected") are not part of the picture
HIDE_NOTIFICATIONS_CSS = ".mantine-Notifications-root { display: none !important; }"
#: a camera's points show well in the viewer's picture with this many pixels; the run's first screenshot with
#: fewer is replaced by a better one if one comes within a quarter of the run (30 s at most)
WELL_SHOWN_PX, PREFER_MAX_S = 2000, 30.0
#: how long the components have to come up, and the screenshot to show everything, s
START_TIMEOUT_S, SHOT_TIMEOUT_S = 120.0, 60.0
#: the longest single wait on the browser while the page comes up, s: a stop (Ctrl-C) is seen within it
BROWSER_STEP_S = 5.0


_T0 = time.monotonic()


def say(text: str) -> None:
    """A progress line on stderr, with the seconds since the tool started."""
    print(f"{PROG}: [{time.monotonic() - _T0:5.1f} s] {text}", file=sys.stderr, flush=True)


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def docs_run(*, deployment: Path = ROBOT, router: str = "", viewer_port: int = 0,
             picture: Path | None = None) -> Deployment:
    """``deployment`` as the pictures run it: its components (not its tools -- the calibration panel serves a
    fixed port -- nor its optional ones), its router at ``router``, sim-viewer on ``viewer_port``, the simulator's
    picture of the run written to ``picture``, no status lines."""
    dep = load_deployment(deployment)
    sets = {"sim-viewer": {"Port": str(viewer_port)} if viewer_port else {},
            "simulator": {"PicturePath": str(picture)} if picture else {}}
    components = tuple(replace(e, overrides=(*e.overrides, *(Entry(k, v, None, origin=PROG)
                                                              for k, v in sets.get(e.command, {}).items())))
                       for e in dep.components if not e.is_tool and not e.optional)
    return replace(dep, router=router or dep.router, components=components, status_every_s=0)


def viewer_scene(dep: Deployment) -> tuple[tuple[float, float, float, float], list[str]]:
    """The floor sim-viewer of ``dep`` draws (x0, z0, x1, z1 mm) and its cameras (the InnerModel's rgbd nodes, in
    the order that gives their colours), from its configuration as it will run."""
    entry = next((e for e in dep.components if e.command == "sim-viewer"), None)
    if entry is None:
        raise DeploymentError(f"{dep.path}: no sim-viewer to take the picture from")
    cfg = config_of(worker_class(entry.command), dep.conf_of(entry))
    im, _ = robot_of(cfg)
    return scene3d.world_bounds(world_of(cfg) if cfg["World"] else None), [n.id for n in im.nodes_of_type("rgbd")]


def three_quarter_view(bounds: tuple[float, float, float, float], *, azimuth: float = math.radians(20),
                       elevation: float = math.radians(58), distance: float = 5800.0,
                       shift: float = 700.0) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) in viser metres of a camera ``distance`` mm from the floor point it looks at, behind
    the arena (our -Z side) turned ``azimuth`` rad towards our +X (pi: in front of it), ``elevation`` rad above
    the floor. It looks at the arena's centre moved ``shift`` mm to the right of the picture, which puts the arena
    left of the GUI panel. The defaults frame arena5x5 whole in a 1280 x 720 window."""
    x0, z0, x1, z1 = bounds
    target = np.array([(x0 + x1) / 2 + shift * math.cos(azimuth), 0.0, (z0 + z1) / 2 + shift * math.sin(azimuth)])
    offset = distance * np.array([math.cos(elevation) * math.sin(azimuth), math.sin(elevation),
                                  -math.cos(elevation) * math.cos(azimuth)])
    return scene3d.to_viser(target + offset).astype(np.float64), scene3d.to_viser(target).astype(np.float64)


def viewer_url(port: int, bounds: tuple[float, float, float, float]) -> str:
    """sim-viewer's page with the 3/4 view set by viser's URL parameters (they take precedence over the
    server's initial view) and viser's logo hidden."""
    position, target = (",".join(f"{float(x):.3f}" for x in v) for v in three_quarter_view(bounds))
    query = {"initialCameraPosition": position, "initialCameraLookAt": target, "initialCameraUp": "0,0,1",
             "hideViserLogo": ""}
    return f"http://127.0.0.1:{port}/?{urlencode(query)}"


def png_bytes(bgr: np.ndarray, *, max_bytes: int = MAX_BYTES) -> bytes:
    """``bgr`` as a PNG (compression 9) of its own size; over ``max_bytes``, with coarser colours (the low 1, 2, ...
    MAX_DROPPED_BITS bits of each channel dropped, each level at its middle) until it fits, or the coarsest.
    Never scaled: a scaled picture has more colours, so more bytes, and its size would depend on what it shows."""
    for bits in range(MAX_DROPPED_BITS + 1):
        img = bgr if bits == 0 else (bgr & np.uint8(0xFF << bits & 0xFF)) | np.uint8(1 << (bits - 1))
        ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise ValueError("cannot encode the PNG")
        if buf.size <= max_bytes:
            break
    return buf.tobytes()


def write_png(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file beside it (no half-written picture)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    shape = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED).shape
    say(f"wrote {path} ({shape[1]} x {shape[0]}, {len(data) / 1000:.0f} kB)")


# ----------------------------------------------------------------------------- the run


class Failed(RuntimeError):
    """The run or the screenshot failed (the message says why)."""


def robot_supervisor(dep: Deployment, names: list[str], *, folder: Path) -> Supervisor:
    """The supervisor of ``dep`` (as ``rc-deploy up`` runs it), its logs in ``folder/logs`` and its state file
    (what ``rc-deploy down`` reads) under ``folder/state``, never over a main job's."""
    saved = os.environ.get("XDG_STATE_HOME")
    os.environ["XDG_STATE_HOME"] = str(folder / "state")
    try:
        return Supervisor(dep, names, log_dir=folder / "logs", prefix="[robot]")
    finally:
        if saved is None:
            os.environ.pop("XDG_STATE_HOME", None)
        else:
            os.environ["XDG_STATE_HOME"] = saved


def make_pictures(*, out: Path = ROOT / "docs", seconds: float = DEFAULT_SECONDS, deployment: Path = ROBOT,
                  keep: Path | None = None) -> dict[str, Path]:
    """Run the robot of ``deployment`` for ``seconds``, shoot sim-viewer's page into ``out/viewer.png``, stop the
    robot and copy the simulator's picture of the run into ``out/run.png``; returns both paths. The components'
    logs go to a temporary folder (``keep``: this one), removed on success. Call it from the main thread (the
    supervisor stops the robot on SIGINT / SIGTERM, then KeyboardInterrupt is raised); Failed says what went
    wrong, DeploymentError what is wrong with the file."""
    folder = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="rc-docs-pictures-"))
    folder.mkdir(parents=True, exist_ok=True)
    router, web = f"tcp/127.0.0.1:{free_port()}", free_port()
    picture = folder / "sim-run.png"
    picture.unlink(missing_ok=True)
    dep = docs_run(deployment=deployment, router=router, viewer_port=web, picture=picture)
    names = check_deployment(dep)
    bounds, cameras = viewer_scene(dep)
    sup = robot_supervisor(dep, names, folder=folder)
    say(f"starting the robot of {deployment} ({', '.join(names)}) on {router}, sim-viewer on "
        f"http://127.0.0.1:{web}; logs in {folder / 'logs'}")
    shot: dict[str, object] = {}

    def shoot_when_ready() -> None:
        try:
            shot["viewer"] = shoot(viewer_url(web, bounds), cameras=cameras, folder=folder, stop=sup.stop,
                                   wait=lambda: wait_for_components(dep, names, seconds=seconds, stop=sup.stop),
                                   prefer_s=min(PREFER_MAX_S, seconds / 4))
            say("stopping the robot (the simulator writes its picture of the run)")
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            # stopped by a signal (Ctrl-C also reaches the browser, which may fail first): an interruption
            shot["error"] = KeyboardInterrupt() if sup.stop.is_set() else exc
        finally:
            sup.stop.set()

    worker = threading.Thread(target=shoot_when_ready, name="rc-docs-pictures-shot", daemon=True)
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    ok = False
    try:
        worker.start()
        # a bound past every wait of the worker (which stops the supervisor when it is done, or fails)
        limit = seconds + 3 * START_TIMEOUT_S + SHOT_TIMEOUT_S + PREFER_MAX_S
        with contextlib.redirect_stdout(sys.stderr):  # the supervisor's lines are progress lines too
            status = sup.run(seconds=limit)
        worker.join(SHOT_TIMEOUT_S)
        if "error" in shot:
            raise shot["error"]
        if "viewer" not in shot:
            if status == 2:
                raise Failed(f"the robot's router could not listen on {router}")
            if worker.is_alive():
                raise Failed(f"no screenshot after {limit:g} s: the robot is stopped")
            raise KeyboardInterrupt  # the supervisor was stopped by a signal: it has stopped the robot
        if not picture.exists():
            raise Failed(f"the simulator wrote no picture of the run ({picture})")
        write_png(out / "viewer.png", png_bytes(shot["viewer"]))
        data = picture.read_bytes()
        if len(data) > MAX_BYTES:
            data = png_bytes(cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR))
        write_png(out / "run.png", data)
        ok = True
        return {"viewer": out / "viewer.png", "run": out / "run.png"}
    finally:
        for sig, handler in handlers.items():  # the supervisor leaves them ignored
            signal.signal(sig, handler)
        if worker.is_alive():  # interrupted before the supervisor ran: the browser is closed too
            sup.stop.set()
            worker.join(SHOT_TIMEOUT_S)
        if ok and keep is None:
            shutil.rmtree(folder, ignore_errors=True)
        elif not ok:
            say(f"the components' logs are kept in {folder / 'logs'}")


def wait_for_components(dep: Deployment, names: Sequence[str], *, seconds: float, stop: threading.Event) -> None:
    """Until every component of ``names`` is alive on ``dep``'s bus, then ``seconds`` more (the run); Failed after
    START_TIMEOUT_S, KeyboardInterrupt once ``stop`` is set (the robot is being stopped)."""
    end = time.monotonic() + START_TIMEOUT_S
    bus = None
    try:
        while True:
            if stop.is_set():
                raise KeyboardInterrupt
            if time.monotonic() > end:
                alive = {p.component for p in discover(bus, timeout_s=0.5)} if bus is not None else set()
                raise Failed(f"after {START_TIMEOUT_S:g} s not every component is alive (missing: "
                             f"{', '.join(n for n in names if n not in alive)})")
            if bus is None:
                try:
                    bus = open_session(tool_session_config(dep, connect=[dep.router]))
                except SessionError:  # the router is not up yet
                    stop.wait(0.5)
                    continue
            if set(names) <= {p.component for p in discover(bus, timeout_s=0.5)}:
                break
            stop.wait(0.5)
    finally:
        if bus is not None:
            bus.close()
    say(f"every component is alive; the robot runs {seconds:g} s")
    if stop.wait(seconds):
        raise KeyboardInterrupt


def open_page(page: Any, url: str, *, stop: threading.Event) -> None:
    """Load ``url`` in ``page`` as soon as sim-viewer serves it (it is starting), until its legend is drawn (the
    scene is being sent); no browser wait longer than BROWSER_STEP_S, so that a stop is seen within it
    (KeyboardInterrupt); Failed after START_TIMEOUT_S."""
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    end = time.monotonic() + START_TIMEOUT_S
    loaded = False
    while True:
        try:
            if not loaded:
                page.goto(url, wait_until="commit", timeout=BROWSER_STEP_S * 1000)
                loaded = True
            page.wait_for_selector(".rc-legend", timeout=BROWSER_STEP_S * 1000)
            return
        except PlaywrightError as exc:
            # not served yet (refused outright, Chromium's own error page replacing the navigation, no answer
            # within the step) or the legend not drawn yet
            waiting = isinstance(exc, PlaywrightTimeout) or "ERR_CONNECTION_REFUSED" in str(exc) \
                or "chrome-error://" in str(exc)
            if not waiting:
                raise
            if time.monotonic() > end:
                raise Failed(f"sim-viewer's page did not show its legend within {START_TIMEOUT_S:g} s") from None
        if stop.wait(0.5):
            raise KeyboardInterrupt


def shows_well(stats: dict[str, float], cameras: Sequence[str]) -> bool:
    """Every camera's points cover WELL_SHOWN_PX pixels of the screenshot whose ``stats`` these are."""
    return all(stats[f"camera_{node}"] >= WELL_SHOWN_PX for node in cameras)


def shoot(url: str, *, cameras: Sequence[str], folder: Path, stop: threading.Event,
          wait: Callable[[], None] = lambda: None, prefer_s: float = 0.0) -> np.ndarray:
    """sim-viewer's page at ``url`` in headless Chromium, loaded as soon as it is served; after ``wait()`` (the
    robot's run) the first screenshot showing the run (BGR), or, when a camera's points are few in it (seen edge
    on, behind a wall), the first within ``prefer_s`` s more where each camera's ``shows_well``; Failed if none
    shows the run within SHOT_TIMEOUT_S (the last one is kept in ``folder``)."""
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    say(f"opening {url} in headless Chromium ({CHROMIUM}, software WebGL)")
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport=WINDOW, device_scale_factor=DEVICE_SCALE)
                open_page(page, url, stop=stop)
                page.add_style_tag(content=HIDE_NOTIFICATIONS_CSS)
                panel_left = page.evaluate(PANEL_LEFT_JS)
                say("sim-viewer's page is up")
                wait()
                say("screenshots until the scene shows the robot, the people, every camera's points and the scan")
                def frames(accept: Callable[[dict[str, float]], bool], timeout_s: float) -> tuple:
                    return screenshot_until(page, accept, timeout_s=timeout_s, cameras=cameras,
                                            panel_left=panel_left, should_stop=stop.is_set)

                bgr, stats, accepted = frames(lambda st: shows_the_run(st, cameras=cameras), SHOT_TIMEOUT_S)
                if accepted and prefer_s > 0 and not shows_well(stats, cameras):
                    counts = ", ".join(f"{n} {stats['camera_' + n]:.0f} px" for n in cameras)
                    say(f"few points of a camera ({counts}): up to {prefer_s:g} s more for a frame with "
                        f"{WELL_SHOWN_PX} px of each")
                    better = frames(lambda st: shows_the_run(st, cameras=cameras) and shows_well(st, cameras),
                                    prefer_s)
                    if better[2]:
                        bgr, stats = better[:2]
            finally:
                browser.close()
    except PlaywrightError as exc:
        raise Failed(f"the browser failed: {' '.join(str(exc).split())[:300]}") from None
    if stop.is_set():
        raise KeyboardInterrupt
    if not accepted:
        cv2.imwrite(str(folder / "viewer-rejected.png"), bgr)
        counts = ", ".join(f"{k} {v:.0f}" if v >= 1 else f"{k} {v:.2f}" for k, v in stats.items())
        raise Failed(f"after {SHOT_TIMEOUT_S:g} s the scene still does not show everything ({counts}); the last "
                     f"screenshot is {folder / 'viewer-rejected.png'}")
    if bgr.shape[:2] != (WINDOW["height"], WINDOW["width"]):
        raise Failed(f"the screenshot is {bgr.shape[1]} x {bgr.shape[0]}, not the window's "
                     f"{WINDOW['width']} x {WINDOW['height']}")
    say("the scene shows it all: " + ", ".join(f"{k} {v:.0f}" if v >= 1 else f"{k} {v:.2f}"
                                               for k, v in stats.items()))
    return bgr


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (exit 2 with one line when the viewer extra is missing: it runs sim-viewer)."""
    require_or_exit(PROG)
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "docs", metavar="DIR",
                        help="where viewer.png and run.png go (default: the repository's docs/)")
    parser.add_argument("--seconds", type=float, default=DEFAULT_SECONDS, metavar="N",
                        help=f"how long the robot runs before the screenshot (default {DEFAULT_SECONDS:g}: the "
                        "simulator's first goal has timed out, so run.png shows a goal's outcome)")
    parser.add_argument("--keep", type=Path, default=None, metavar="DIR",
                        help="keep the components' logs (and the run's files) in DIR")
    args = parser.parse_args(argv)
    if args.seconds < 0:
        parser.error("--seconds: expected a number >= 0")
    missing = browser_missing()
    if missing:
        print(f"{PROG}: cannot shoot sim-viewer's page: {missing}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, _interrupt)  # as Ctrl-C: the robot is stopped on the way out
    try:
        make_pictures(out=args.out, seconds=args.seconds, keep=args.keep)
    except DeploymentError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except Failed as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the robot is stopped", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
