"""The calibration panel: a viser page over a ``CalibrationSession`` (what it shows and offers:
``CalibrationPanel``; for the user: tools/README.md, "rc-calibrate").

viser's frame is Z-up metres: a point of ours (mm; X right, Y up, Z forward) is drawn at
``(z, -x, y) / 1000`` (``scene3d.to_viser``); a rotation R of ours is ``C R`` there, C the same axes map.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np
import viser
import viser.transforms as vtf

from rclaser.components.lib.scene3d import (
    CAMERA_COLOURS,
    SCAN_HEIGHT,
    configure_scene,
    draw_floor,
    hex_colour,
    scan_ends,
    to_viser,
)

from . import auto
from .blind import FloorLayers
from .mounts import NodePose
from .preview import camera_cloud, camera_partial, fused_scan
from .session import CalibrationSession

#: our axes in viser's: viser = C @ ours
C = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
PLANE_COLOURS = {"MinHeight": (0, 200, 60), "MaxHeight": (235, 20, 20), "MinHeightNeg": (30, 110, 255)}
GREY = (120, 120, 120)
#: preview pixels: every n-th row and column of a 640-wide camera (scaled to its width)
PREVIEW_STRIDE_AT_640 = 3


def group_colour(camera_colour: tuple[int, int, int], group: str) -> tuple[int, int, int]:
    """A cloud group's colour from its camera's: obstacle as is, floor dark, hole pale, the rest grey."""
    c = np.array(camera_colour, float)
    if group == "floor":
        c = c * 0.4
    elif group == "hole":
        c = c * 0.5 + 127
    elif group != "obstacle":
        c = np.array(GREY, float) * 0.8 + c * 0.2
    return tuple(int(v) for v in np.clip(c, 0, 255))


class CalibrationPanel:
    """Serves ``session`` on ``server``; ``on_save`` (optional) is called after a save (live: the running
    laserrgbd reloads). Every change of a pose or parameter redraws at once; ``timings_ms`` keeps how long
    each camera's re-projection plus its preview's send took (Python side), ms.

    Shows, in the laser base frame, the InnerModel's frames (base, robot, camera mounts, cameras, lasers),
    the footprint, a floor grid, each camera's cloud as laserrgbd classifies it (obstacle: the camera's
    colour; floor: the same, dark; hole: the same, pale; out of range / body / ceiling / outside the FOV:
    grey), the MinHeight (green), MaxHeight (red) and MinHeightNeg (blue) planes, and the fused scan by
    beam state. In *calibration mode* (the paper's) every camera's obstacle points are drawn flat at the
    virtual laser's plane, over the scan: the projections of cameras that see the same object must
    coincide. Per camera: pose sliders (each with its number field) for its mount node (tx, ty, tz mm; rx, ry, rz
    degrees) and a transform gizmo on the camera; scan parameters; the automatic steps, each shown with
    its residuals and applied only on Accept; Save and Revert.
    """

    def __init__(self, server: viser.ViserServer, session: CalibrationSession, *,
                 footprint: tuple[float, float] | None = None,
                 on_save: Callable[[], str] | None = None) -> None:
        self.server, self.s, self.on_save = server, session, on_save
        self.lock = threading.RLock()
        self.timings_ms: deque[float] = deque(maxlen=500)
        self.partials: dict[str, object] = {}
        self.clouds: dict[str, object] = {}  # each camera's last preview (CloudPreview), as drawn
        self.proposals: list[auto.Proposal] = []
        self.syncing = False
        self.calibration_mode = False
        self.show = {"obstacle": True, "hole": True, "floor": True, "out of range": False}
        r = session.spec.max_range
        configure_scene(server, (-r, -r, r, r))
        draw_floor(server.scene, (-r - 500, -r - 500, r + 500, r + 500), name="/floor")
        self.floor = FloorLayers(server.scene, session)
        body = self.floor.body.footprint
        self._draw_footprint(footprint or (body.width, body.depth))
        self._draw_frames()
        self._build_gui()
        self._draw_planes()
        self.redraw_all()

    # ------------------------------------------------------------------ scene
    @property
    def frozen(self) -> bool:
        """The user froze the frames (live frames are not taken in meanwhile)."""
        return bool(self.freeze_box.value)

    def colour(self, camera: str) -> tuple[int, int, int]:
        """The camera's colour (by its index among the InnerModel's rgbd nodes)."""
        return CAMERA_COLOURS[self.s.cameras.index(camera) % len(CAMERA_COLOURS)]

    def _draw_footprint(self, footprint: tuple[float, float]) -> None:
        w, d = footprint[0] / 2, footprint[1] / 2
        corners = np.array([[-w, 5, -d], [w, 5, -d], [w, 5, d], [-w, 5, d]])
        segs = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
        self.server.scene.add_line_segments("/footprint", points=to_viser(segs), colors=(250, 250, 250),
                                            thickness=0.02)

    def _frame_pose(self, matrix: np.ndarray) -> tuple[tuple, tuple]:
        wxyz = vtf.SO3.from_matrix(C @ matrix[:3, :3]).wxyz
        return tuple(float(v) for v in wxyz), tuple(float(v) for v in to_viser(matrix[:3, 3]))

    def _draw_frames(self) -> None:
        s, scene = self.s, self.server.scene
        self.frame_handles: dict[str, object] = {}
        nodes = [s.base_id] + [n.id for n in s.im.nodes_of_type("differentialrobot") + s.im.nodes_of_type(
            "omnirobot") + s.im.nodes_of_type("laser")]
        for cam in s.cameras:
            nodes += [s.mounts[cam].node, cam]
        for node in dict.fromkeys(nodes):
            self._place_frame(node)
        self.gizmos = {}
        for cam in s.cameras:
            wxyz, pos = self._frame_pose(s.base_from_camera(cam))
            g = scene.add_transform_controls(f"/gizmo/{cam}", scale=0.35, wxyz=wxyz, position=pos, visible=False)
            g.on_update(lambda _e, cam=cam, g=g: self._gizmo_moved(cam, g))
            self.gizmos[cam] = g

    def _place_frame(self, node: str) -> None:
        wxyz, pos = self._frame_pose(self.s.im.transformation_matrix(self.s.base_id, node))
        small = node not in self.s.cameras and node != self.s.base_id
        h = self.frame_handles.get(node)
        if h is None:
            self.frame_handles[node] = self.server.scene.add_frame(
                f"/frames/{node}", axes_length=0.12 if small else 0.25, axes_radius=0.006, wxyz=wxyz, position=pos)
            self.server.scene.add_label(f"/frames/{node}/label", node, font_screen_scale=0.7)
        else:
            h.wxyz, h.position = wxyz, pos

    def _draw_planes(self) -> None:
        spec, r = self.s.spec, self.s.spec.max_range * 2 / 1000
        for key, y in (("MinHeight", spec.min_height), ("MaxHeight", spec.max_height),
                       ("MinHeightNeg", spec.min_height_neg)):
            self.server.scene.add_box(f"/planes/{key}", color=PLANE_COLOURS[key], dimensions=(r, r, 0.002),
                                      opacity=0.05, position=(0.0, 0.0, y / 1000), cast_shadow=False,
                                      receive_shadow=False, visible=self.planes_box.value)

    def redraw_camera(self, camera: str) -> float:
        """Re-project ``camera`` (its cloud and its part of the scan) and send its preview; ms taken."""
        t0 = time.perf_counter()
        with self.lock:
            frame = self.s.frames.get(camera)
            b = self.s.base_from_camera(camera)
            self._place_frame(self.s.mounts[camera].node)
            self._place_frame(camera)
            if frame is None:
                self.partials.pop(camera, None)
                return 0.0
            stride = max(1, round(PREVIEW_STRIDE_AT_640 * frame.camera.width / 640))
            cloud = camera_cloud(frame, spec=self.s.spec, base_from_camera=b, stride=stride)
            self.clouds[camera] = cloud
            self.partials[camera] = camera_partial(frame, spec=self.s.spec, base_from_camera=b,
                                                   decimation=self.s.decimation)
            for group, mask in cloud.group.items():
                pts = cloud.points[mask]
                if self.calibration_mode:
                    if group not in ("obstacle", "hole"):
                        pts = pts[:0]
                    else:
                        pts = pts.copy()
                        pts[:, 1] = SCAN_HEIGHT + 10
                visible = self.show[group] or (self.calibration_mode and group in ("obstacle", "hole"))
                self.server.scene.add_point_cloud(f"/cameras/{camera}/{group.replace(' ', '_')}",
                                                  points=to_viser(pts), colors=group_colour(self.colour(camera), group),
                                                  point_size=0.02, point_shading="flat", visible=visible)
        ms = (time.perf_counter() - t0) * 1000
        self.timings_ms.append(ms)
        return ms

    def redraw_scan(self) -> None:
        """The fused scan of every camera's current partial."""
        with self.lock:
            scan = fused_scan(list(self.partials.values()), spec=self.s.spec)
            ends, colours = scan_ends(scan, np.eye(4))
            self.server.scene.add_point_cloud("/scan", points=to_viser(ends), colors=colours, point_size=0.06,
                                              point_shading="flat", precision="float32")
            self.scan = scan

    def redraw_all(self) -> None:
        """Every camera, then the scan and the blind areas."""
        for cam in self.s.cameras:
            self.redraw_camera(cam)
        self.redraw_scan()
        self.redraw_blind()

    def redraw_blind(self) -> None:
        """The floor no camera sees within 2 m as the cameras are placed now, and its share in the panel."""
        with self.lock:
            self.floor.redraw_blind()
        if self.floor.blind_visible:
            self.blind_md.content = (f"blind floor within 2 m (red): {100 * self.floor.blind_fraction:.0f} % "
                                     "(rc-coverage measures the layout)")

    def pose_changed(self, camera: str) -> None:
        """A camera moved: its cloud, its gizmo, its fields, the scan and the blind areas follow."""
        self.redraw_camera(camera)
        self.redraw_scan()
        self.redraw_blind()
        self._sync_fields(camera)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui, s = self.server.gui, self.s
        gui.configure_theme(control_width="large")
        gui.add_markdown(f"**rc-calibrate** · laser base `{s.base_id}` · `{s.im_path.name}`  \n"
                         "Units: mm and degrees. Poses are those of each camera's mount node.")
        with gui.add_folder("View"):
            self.mode_box = gui.add_checkbox("Calibration mode", False, hint="every camera's obstacles flat at the "
                                             "virtual laser's plane, over the scan: make them coincide")
            self.mode_box.on_update(lambda _e: self._set_mode(self.mode_box.value))
            self.planes_box = gui.add_checkbox("Height planes", True)
            self.planes_box.on_update(lambda _e: self._draw_planes())
            self.group_boxes = {}
            for group in self.show:
                box = gui.add_checkbox(f"Show {group}", self.show[group])
                box.on_update(lambda _e, g=group, b=box: self._show_group(g, b.value))
                self.group_boxes[group] = box
            self.freeze_box = gui.add_checkbox("Freeze frames", False, hint="live: keep the frames shown (and used "
                                               "by the automatic steps) until unticked")
            self.blind_box = gui.add_checkbox("Blind areas", True, hint="the floor no camera sees within 2 m, red "
                                              "(the robot's body hides what is behind it)")
            self.blind_box.on_update(lambda _e: (self.floor.show_blind(self.blind_box.value), self.redraw_blind()))
            self.blind_md = gui.add_markdown("")
            self.gizmo_box = gui.add_checkbox("Gizmos", False, hint="drag a camera's frame to move it")
            self.gizmo_box.on_update(lambda _e: [setattr(g, "visible", self.gizmo_box.value)
                                                 for g in self.gizmos.values()])
            gui.add_html(self._legend())
        self.fields: dict[str, dict[str, viser.GuiSliderHandle]] = {}
        with gui.add_folder("Cameras"):
            for cam in s.cameras:
                mount = s.mounts[cam]
                with gui.add_folder(f"{cam}", expand_by_default=cam == s.cameras[0]):
                    gui.add_markdown(f"mount node `{mount.node}`" + (" (inserted)" if mount.inserted else ""))
                    self.fields[cam] = {}
                    pose = s.pose(cam).as_dict()
                    for key in ("tx", "ty", "tz", "rx", "ry", "rz"):
                        angle = key.startswith("r")
                        value = math.degrees(pose[key]) if angle else pose[key]
                        lo, hi, step = (-180.0, 180.0, 0.05) if angle else (value - 1000.0, value + 1000.0, 1.0)
                        unit = "deg" if angle else "mm"
                        # viser's slider carries its own number field: type a value or drag
                        slider = gui.add_slider(f"{key} ({unit})", min=lo, max=hi, step=step, initial_value=value)
                        slider.on_update(lambda _e, c=cam, k=key, h=slider: self._field_edited(c, k, h.value))
                        self.fields[cam][key] = slider
        with gui.add_folder("Scan parameters"):
            self.param_fields = {}
            for key, value in s.param_values().items():
                shown = math.degrees(value) if key == "FOV" else value
                step = 1 if key == "LaserSize" else 1.0
                label = f"{key} ({'deg' if key == 'FOV' else 'beams' if key == 'LaserSize' else 'mm'})"
                h = gui.add_number(label, initial_value=shown, step=step)
                h.on_update(lambda _e, k=key, hh=h: self._param_edited(k, hh.value))
                self.param_fields[key] = h
        with gui.add_folder("Automatic"):
            self.ref_menu = gui.add_dropdown("Reference camera", s.cameras, initial_value=s.cameras[0])
            gui.add_button("Level from the floor").on_click(lambda _e: self._propose("level"))
            gui.add_button("Align overlapping cameras").on_click(lambda _e: self._propose("align"))
            self.proposal_md = gui.add_markdown("")
            self.accept_button = gui.add_button("Accept", disabled=True, color="green")
            self.accept_button.on_click(lambda _e: self._accept())
            self.discard_button = gui.add_button("Discard", disabled=True)
            self.discard_button.on_click(lambda _e: self._discard())
        with gui.add_folder("Files"):
            gui.add_button("Save", color="blue").on_click(lambda _e: self._save())
            gui.add_button("Revert").on_click(lambda _e: self._revert())
            self.status_md = gui.add_markdown("")

    def _legend(self) -> str:
        rows = []
        for cam in self.s.cameras:
            sw = "".join(f'<span title="{g}" style="display:inline-block;width:12px;height:12px;margin-right:2px;'
                         f'background:{hex_colour(group_colour(self.colour(cam), g))}"></span>' for g in self.show)
            rows.append(f"<div>{sw} {cam}</div>")
        return ('<div style="font-size:12px">' + "".join(rows) + "<div>swatches: obstacle, hole, floor, out of range"
                "</div><div>scan: red hit, green free, violet unknown</div>"
                "<div>floor: red, blind (no camera sees it); live, laserrgbd's local map: teal free, magenta "
                "occupied</div>"
                "<div>planes: green MinHeight, red MaxHeight, blue MinHeightNeg</div></div>")

    def _set_mode(self, on: bool) -> None:
        self.calibration_mode = on
        self.redraw_all()

    def _show_group(self, group: str, on: bool) -> None:
        self.show[group] = on
        self.redraw_all()

    def _sync_fields(self, camera: str) -> None:
        pose = self.s.pose(camera).as_dict()
        self.syncing = True
        try:
            for key, slider in self.fields[camera].items():
                v = math.degrees(pose[key]) if key.startswith("r") else pose[key]
                if not key.startswith("r"):
                    slider.min, slider.max = min(slider.min, v), max(slider.max, v)
                if abs(slider.value - v) > 1e-9:
                    slider.value = v
            wxyz, pos = self._frame_pose(self.s.base_from_camera(camera))
            g = self.gizmos[camera]
            g.wxyz, g.position = wxyz, pos
        finally:
            self.syncing = False

    def _field_edited(self, camera: str, key: str, value: float) -> None:
        if self.syncing:
            return
        with self.lock:
            pose = self.s.pose(camera).as_dict()
            pose[key] = math.radians(value) if key.startswith("r") else float(value)
            self.s.set_pose(camera, NodePose(**pose))
        self.pose_changed(camera)

    def _gizmo_moved(self, camera: str, gizmo: object) -> None:
        if self.syncing:
            return
        m = np.eye(4)
        m[:3, :3] = C.T @ vtf.SO3(np.asarray(gizmo.wxyz)).as_matrix()
        m[:3, 3] = C.T @ (np.asarray(gizmo.position, float) * 1000.0)
        with self.lock:
            self.s.set_base_from_camera(camera, m)
        self.pose_changed(camera)

    def _param_edited(self, key: str, value: float) -> None:
        if self.syncing:
            return
        try:
            with self.lock:
                self.s.set_params(**{key: math.radians(value) if key == "FOV" else value})
        except ValueError as exc:
            self.status_md.content = f"**{key} refused:** {exc}"
            return
        self._draw_planes()
        self.redraw_all()

    # ------------------------------------------------------------------ steps
    def _propose(self, step: str) -> None:
        self.proposal_md.content = f"*running {step}…*"
        with self.lock:
            self.proposals = (self.s.auto_level() if step == "level"
                              else self.s.auto_align(reference=self.ref_menu.value))
        self.proposal_md.content = proposals_markdown(self.proposals)
        any_estimate = any(p.after is not None for p in self.proposals)
        self.accept_button.disabled = self.discard_button.disabled = not any_estimate

    def _accept(self) -> None:
        with self.lock:
            n = self.s.accept(self.proposals)
            cams = [p.camera for p in self.proposals if p.after is not None]
        self.proposals = []
        self.accept_button.disabled = self.discard_button.disabled = True
        self.proposal_md.content += f"\n\n**Accepted** ({n} cameras). Save to keep."
        for cam in cams:
            self.pose_changed(cam)

    def _discard(self) -> None:
        self.proposals = []
        self.accept_button.disabled = self.discard_button.disabled = True
        self.proposal_md.content = "*discarded*"

    def _save(self) -> None:
        try:
            with self.lock:
                written = self.s.save()
            note = self.on_save() if self.on_save else ""
        except Exception as exc:  # noqa: BLE001 - shown to the user; the panel keeps running
            self.status_md.content = f"**Save failed:** {exc}"
            return
        self.status_md.content = "**Saved:** " + "; ".join(f"`{w}`" for w in written) + (f"  \n{note}" if note else "")

    def _revert(self) -> None:
        with self.lock:
            self.s.revert()
        self.syncing = True
        try:
            for key, h in self.param_fields.items():
                v = self.s.param_values()[key]
                h.value = math.degrees(v) if key == "FOV" else v
        finally:
            self.syncing = False
        self._draw_planes()
        for cam in self.s.cameras:
            self._sync_fields(cam)
        self.redraw_all()
        self.status_md.content = "**Reverted** to the files' poses and parameters."


def proposals_markdown(proposals: list[auto.Proposal]) -> str:
    """A table of a step's proposals: per camera the residual before and after (mm) and the note."""
    if not proposals:
        return "*no camera has a frame*"
    rows = ["| camera | before | after | |", "|---|---|---|---|"]
    for p in proposals:
        def mm(v: float) -> str:
            return "–" if not math.isfinite(v) else f"{v:.1f}"
        rows.append(f"| {p.camera} | {mm(p.residual_before)} | {mm(p.residual_after)} | {p.note or 'estimated'} |")
    return f"**{proposals[0].step}**: {proposals[0].residual}, mm\n\n" + "\n".join(rows)
