"""A fast numpy/OpenCV rasteriser of the sim scene: the ``renderer="opencv"`` of :class:`SimCamera`.

It draws the same scene PyBullet's TinyRenderer draws, from the same camera with the same intrinsics
(OpenCV pixel convention: pixel centres at integer coordinates, ``u = fx x/z + cx``):

* the **static background** once per camera set-up: the floor plane and the board's textured top,
  the board texture (:func:`~armbt.drivers.sim.world.board_texture`) area-filtered to about one texel
  per image pixel and warped into the image by the board-plane homography (``cv2.warpPerspective``);
* every **other visual shape** each frame (blocks, distractors, arm links): boxes, cylinders (32
  facets) and convex meshes (their convex hull), posed from ``getBasePositionAndOrientation`` /
  ``getLinkStates`` and ``getVisualShapeData``. Each front-facing face is a convex polygon filled
  where a pixel centre lies inside it (the same coverage rule as a triangle rasteriser, no
  anti-aliasing) and nearer than what is drawn there already: faces go far to near and the depth
  test is per pixel against the face's plane, so the depth image is exact metric ``z`` along the
  optical axis (the tiny renderer's convention, aligned to colour by construction).

Shading is TinyRenderer's model, per face (flat faces have one normal): ``colour = base * (ambient
+ diffuse * max(0, n.l) + specular * max(0, r.v)^2)`` truncated to an integer, with ``ambient 0.6,
diffuse 0.35, specular 0.05`` (PyBullet's defaults), ``l`` the unit light direction, ``r`` the
light's reflection about ``n`` and ``v`` the direction back along the optical axis. Measured on
TinyRenderer frames: top faces 0.953 of the base colour, a side facing the light 0.725, one facing
away 0.600, matched to the unit. No shadows (the sim camera's default has none either).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

AMBIENT, DIFFUSE, SPECULAR, SHININESS = 0.6, 0.35, 0.05, 2.0
CYLINDER_FACETS = 32
_BOX, _CYLINDER, _MESH = 3, 4, 5  # pybullet GEOM_* ids


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _box_faces(ext) -> list[tuple[np.ndarray, np.ndarray]]:
    hx, hy, hz = (float(e) / 2 for e in ext[:3])
    c = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    # corner index = 4 * (sx > 0) + 2 * (sy > 0) + (sz > 0)
    quads = {(1, 0, 0): [4, 6, 7, 5], (-1, 0, 0): [0, 1, 3, 2], (0, 1, 0): [2, 3, 7, 6],
             (0, -1, 0): [0, 4, 5, 1], (0, 0, 1): [1, 5, 7, 3], (0, 0, -1): [0, 2, 6, 4]}
    return [(c[idx], np.array(n, dtype=float)) for n, idx in quads.items()]


def _cylinder_faces(length: float, radius: float, n: int = CYLINDER_FACETS):
    a = 2 * math.pi * (np.arange(n) + 0.5) / n
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    h = length / 2
    top = np.column_stack([ring, np.full(n, h)])
    bottom = np.column_stack([ring, np.full(n, -h)])
    faces = [(top, np.array([0.0, 0.0, 1.0])), (bottom[::-1], np.array([0.0, 0.0, -1.0]))]
    for k in range(n):
        j = (k + 1) % n
        mid = (a[k] + (a[j] if j else a[j] + 2 * math.pi)) / 2
        faces.append((np.array([bottom[k], bottom[j], top[j], top[k]]),
                      np.array([math.cos(mid), math.sin(mid), 0.0])))
    return faces


def _hull_faces(vertices, tol: float = 1e-7) -> list[tuple[np.ndarray, np.ndarray]]:
    """Faces of the convex hull of ``vertices`` (small meshes: every plane through three vertices
    with all vertices on its inner side is a face; its vertices ordered around its centre)."""
    v = np.unique(np.round(np.asarray(vertices, dtype=float), 9), axis=0)
    n = len(v)
    centre = v.mean(axis=0)
    seen, faces = [], []
    for a in range(n):
        for b in range(a + 1, n):
            ab = v[b] - v[a]
            cs = np.arange(b + 1, n)
            if not len(cs):
                continue
            normals = np.cross(ab, v[cs] - v[a])
            lens = np.linalg.norm(normals, axis=1)
            for _c, nrm, ln in zip(cs, normals, lens):
                if ln < 1e-12:
                    continue
                nrm = nrm / ln
                if nrm @ (v[a] - centre) < 0:
                    nrm = -nrm
                off = (v - v[a]) @ nrm
                if off.max() > tol:
                    continue
                if any(np.allclose(nrm, m, atol=1e-6) for m in seen):
                    continue
                seen.append(nrm)
                pts = v[np.abs(off) <= tol]
                fc = pts.mean(axis=0)
                e1 = pts[0] - fc
                e1 /= np.linalg.norm(e1)
                e2 = np.cross(nrm, e1)
                ang = np.arctan2((pts - fc) @ e2, (pts - fc) @ e1)
                faces.append((pts[np.argsort(ang)], nrm))
    return faces


def _wm():
    from ... import world

    return world


_BACKGROUNDS: dict = {}


@lru_cache(maxsize=4)
def _board_texture_filtered(family: str, ppm_img: float, desk=None):
    """The board texture area-filtered to ~1.5 texels per image pixel (a camera pixel integrates its
    footprint; TinyRenderer's nearest sampling aliases instead): (image, metres per texel x, y)."""
    import cv2

    from ... import world as wm
    from .world import BOARD_PPM, board_texture

    desk = desk or wm.board()
    tex = board_texture(family, desk=desk)
    (x0, x1), (y0, y1) = desk.x, desk.y
    scale = min(1.0, 1.5 * ppm_img / BOARD_PPM)
    th, tw = tex.shape[:2]
    small = cv2.resize(tex, (max(1, int(round(tw * scale))), max(1, int(round(th * scale)))),
                       interpolation=cv2.INTER_AREA)
    return small, (x1 - x0) / small.shape[1], (y1 - y0) / small.shape[0]


class _Part:
    """One visual shape: faces in its body/link frame, base colour, and where to read its pose."""

    __slots__ = ("body", "link", "verts", "normals", "sizes", "starts", "first", "base", "local")

    def __init__(self, body, link, faces, rgba, local_pos, local_orn):
        self.body, self.link = body, link
        T = np.eye(4)
        T[:3, :3] = _quat_matrix(local_orn)
        T[:3, 3] = local_pos
        self.local = T
        self.sizes = [len(f) for f, _ in faces]
        self.starts = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int)
        self.first = self.starts[:-1]  # one vertex of each face (its plane offset)
        self.verts = np.concatenate([f for f, _ in faces]) @ T[:3, :3].T + T[:3, 3]
        self.normals = np.array([n for _, n in faces]) @ T[:3, :3].T
        # TinyRenderer multiplies its (white) texture byte by the float colour into a byte
        self.base = np.floor(255.0 * np.float32(np.asarray(rgba[:3], dtype=np.float32))).astype(np.float64)


class FastRenderer:
    """Rasterises ``world`` as seen by ``camera`` (a :class:`~armbt.drivers.sim.camera.SimCamera`)."""

    def __init__(self, world, camera, light_direction=(0.4, -0.3, 1.0)):
        self.world, self.camera = world, camera
        light = np.asarray(light_direction, dtype=float)
        self.light = light / np.linalg.norm(light)
        self._key = None
        self._parts: list[_Part] = []
        self._n_bodies = -1
        self._bg = self._bg_request = None

    # -- set-up -----------------------------------------------------------------------------
    def _shade(self, normals_world: np.ndarray) -> np.ndarray:
        """Per-face shading factor (TinyRenderer's ambient + diffuse + specular)."""
        n = np.atleast_2d(normals_world)
        ndl = n @ self.light
        r = 2.0 * ndl[:, None] * n - self.light
        r /= np.linalg.norm(r, axis=1, keepdims=True)
        back = -self.world_from_camera[:3, 2]  # towards the camera
        spec = np.maximum(r @ back, 0.0) ** SHININESS
        return AMBIENT + DIFFUSE * np.maximum(ndl, 0.0) + SPECULAR * spec

    def _setup(self) -> None:
        cam = self.camera
        k = cam.true_intrinsics  # what the sensor really does (the reported intrinsics may differ)
        self.W, self.H = int(k.width), int(k.height)
        self.fx, self.fy, self.cx, self.cy = float(k.fx), float(k.fy), float(k.cx), float(k.cy)
        self.K = np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])
        self.world_from_camera = cam.world_from_camera.copy()
        self.camera_from_world = np.linalg.inv(self.world_from_camera)
        self.near, self.far = float(cam.config.near), float(cam.config.far)
        self._background()
        self._key = (self.W, self.H, self.fx, self.cx, self.cy, tuple(self.world_from_camera.ravel()))

    def _plane_depth(self, z_world: float) -> np.ndarray:
        """Depth (m along the optical axis) of the horizontal plane z = z_world at every pixel centre."""
        n_c = self.camera_from_world[:3, :3] @ np.array([0.0, 0.0, 1.0])
        p0 = self.camera_from_world[:3, :3] @ np.array([0.0, 0.0, z_world]) + self.camera_from_world[:3, 3]
        d = float(n_c @ p0)
        u = (np.arange(self.W) - self.cx) / self.fx
        v = (np.arange(self.H) - self.cy) / self.fy
        denom = n_c[0] * u[None, :] + n_c[1] * v[:, None] + n_c[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            z = d / denom
        z[~np.isfinite(z) | (z < self.near) | (z > self.far)] = np.inf
        return z

    def _homography(self, z_world: float, world_from_src: np.ndarray) -> np.ndarray:
        """Image-from-source homography of the plane z = z_world; ``world_from_src`` (3x3) maps source
        pixel (c, r, 1) to world (x, y, 1) on that plane."""
        R, t = self.camera_from_world[:3, :3], self.camera_from_world[:3, 3]
        plane = np.column_stack([R[:, 0], R[:, 1], R[:, 2] * z_world + t])  # (x, y, 1) -> camera
        return self.K @ plane @ world_from_src

    def _background(self) -> None:
        """Floor and textured board (static bodies) as seen from this camera: cached per process, so
        every new world with the same board and camera (benchmarks, evaluation runs) reuses it."""
        from ... import world as wm
        from .world import BOARD_THICKNESS

        world, p, cid = self.world, self.world.p, self.world.client
        floor = p.getVisualShapeData(world.floor, physicsClientId=cid)[0]
        fpos = p.getBasePositionAndOrientation(world.floor, physicsClientId=cid)[0]
        fz = float(fpos[2] + floor[5][2] + floor[3][2] / 2)  # the floor box's top face
        half = np.array(floor[3][:2]) / 2
        flo, fhi = tuple(np.array(fpos[:2]) - half), tuple(np.array(fpos[:2]) + half)
        fcol = tuple(float(c) for c in floor[7][:3])
        bz = float(p.getBasePositionAndOrientation(world.board, physicsClientId=cid)[0][2] + BOARD_THICKNESS / 2)
        desk = wm.board()
        (x0, x1), (y0, y1) = desk.x, desk.y
        # (pybullet does not report a texture set by changeVisualShape; SimWorld textures its board
        # unless built with textures=False, which nothing uses)
        family = getattr(world, "tag_family", None) if getattr(world, "textures", True) else None
        key = (family, self.W, self.H, self.fx, self.fy, self.cx, self.cy, self.world_from_camera.tobytes(),
               fz, flo, fhi, fcol, bz, (x0, x1, y0, y1), tuple(sorted(desk.tags.items())), desk.tag_size,
               tuple(self.light))
        # drawn where it is first used (no PyBullet call needed for it): a copy of this renderer without
        # the world, in another process, draws it there
        self._bg, self._bg_request = _BACKGROUNDS.get(key), (key, (fz, flo, fhi, fcol, bz, (x0, x1, y0, y1), family))

    def _drawn_background(self) -> tuple[np.ndarray, np.ndarray]:
        if self._bg is None:
            key, args = self._bg_request
            cached = _BACKGROUNDS.get(key)
            if cached is None:
                cached = self._draw_background(*args)
                if len(_BACKGROUNDS) >= 4:
                    _BACKGROUNDS.pop(next(iter(_BACKGROUNDS)))
                _BACKGROUNDS[key] = cached
            self._bg = cached
        return self._bg

    @property
    def bg_rgb(self) -> np.ndarray:
        """The static background's colour (floor and textured board), read-only."""
        return self._drawn_background()[0]

    @property
    def bg_depth(self) -> np.ndarray:
        """The static background's depth (m; inf where nothing), read-only."""
        return self._drawn_background()[1]

    def prepare(self) -> None:
        """Take from the world now what rendering needs of it -- the camera's set-up, the background's
        parameters, the parts -- drawing nothing: a copy without the world (a recording's painter)
        then renders from :meth:`snapshot` s and draws the background itself."""
        self._setup()
        self.snapshot()

    def _draw_background(self, fz, flo, fhi, fcol, bz, rect, family):
        import cv2

        W, H = self.W, self.H
        shade = float(self._shade(np.array([0.0, 0.0, 1.0]))[0])
        rgb = np.zeros((H, W, 3), dtype=np.uint8)
        depth = np.full((H, W), np.inf, dtype=np.float32)
        zf = self._plane_depth(fz)
        on_floor = np.isfinite(zf) & self._inside_rect(fz, flo, fhi)
        base = np.floor(255.0 * np.float32(np.asarray(fcol, dtype=np.float32)))
        rgb[on_floor] = np.minimum(np.floor(base * shade), 255).astype(np.uint8)
        depth[on_floor] = zf[on_floor]
        x0, x1, y0, y1 = rect
        zb = self._plane_depth(bz)
        on_board = np.isfinite(zb) & self._inside_rect(bz, (x0, y0), (x1, y1))
        if family:
            ppm_img = self.fx / (float(np.median(zb[on_board])) if on_board.any() else 1.0)
            small, sx, sy = _board_texture_filtered(family, ppm_img, _wm().board())
            # texel (c, r) centre: x = x0 + (c + 0.5) sx, y = y1 - (r + 0.5) sy
            world_from_src = np.array([[sx, 0, x0 + 0.5 * sx], [0, -sy, y1 - 0.5 * sy], [0, 0, 1.0]])
            Hm = self._homography(bz, world_from_src)
            warped = cv2.warpPerspective(small, Hm, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            # TinyRenderer's per-channel truncation of texel x shading
            lut = np.minimum(np.floor(np.arange(256) * shade), 255).astype(np.uint8)
            rgb[on_board] = cv2.LUT(warped, lut)[on_board]
        else:
            rgb[on_board] = min(int(255 * shade), 255)
        depth[on_board] = zb[on_board]
        rgb.setflags(write=False)
        depth.setflags(write=False)
        return rgb, depth

    def _inside_rect(self, z_world, lo, hi) -> np.ndarray:
        """Pixels whose ray meets the plane z = z_world inside the rectangle [lo, hi] (x, y)."""

        corners = np.array([[lo[0], lo[1], z_world], [hi[0], lo[1], z_world], [hi[0], hi[1], z_world],
                            [lo[0], hi[1], z_world]])
        mask = np.zeros((self.H, self.W), dtype=bool)
        uv, ok = self._project(corners)
        if not ok.all():  # rectangle crosses the camera plane: test every pixel on the plane
            return np.ones((self.H, self.W), dtype=bool)
        self._fill(mask, uv, True)
        return mask

    def _project(self, P_world: np.ndarray):
        pc = P_world @ self.camera_from_world[:3, :3].T + self.camera_from_world[:3, 3]
        z = pc[:, 2]
        ok = z > self.near
        zs = np.where(ok, z, 1.0)
        return np.stack([self.fx * pc[:, 0] / zs + self.cx, self.fy * pc[:, 1] / zs + self.cy], axis=1), ok

    def _fill(self, mask: np.ndarray, uv: np.ndarray, value) -> None:
        """Set mask where the pixel centre is inside the convex polygon uv (exact half-plane test)."""
        box = self._bbox(uv)
        if box is None:
            return
        c0, c1, r0, r1 = box
        inside = self._inside(uv, c0, c1, r0, r1)
        mask[r0:r1, c0:c1][inside] = value

    def _bbox(self, uv):
        c0 = max(0, int(math.ceil(uv[:, 0].min() - 1e-9)))
        c1 = min(self.W, int(math.floor(uv[:, 0].max() + 1e-9)) + 1)
        r0 = max(0, int(math.ceil(uv[:, 1].min() - 1e-9)))
        r1 = min(self.H, int(math.floor(uv[:, 1].max() + 1e-9)) + 1)
        if c1 <= c0 or r1 <= r0:
            return None
        return c0, c1, r0, r1

    @staticmethod
    def _inside(uv, c0, c1, r0, r1) -> np.ndarray:
        a = np.roll(uv, -1, axis=0) - uv  # edge vectors
        area = float(np.sum(uv[:, 0] * np.roll(uv[:, 1], -1) - np.roll(uv[:, 0], -1) * uv[:, 1]))
        s = 1.0 if area >= 0 else -1.0
        U = np.arange(c0, c1, dtype=np.float64)
        V = np.arange(r0, r1, dtype=np.float64)
        # edge function e_i(u, v) = a_x (v - v_i) - a_y (u - u_i) >= 0 inside (for positive area)
        ex = (-s * a[:, 1])[:, None, None]
        ey = (s * a[:, 0])[:, None, None]
        e0 = (s * (a[:, 1] * uv[:, 0] - a[:, 0] * uv[:, 1]))[:, None, None]
        e = ex * U[None, None, :] + ey * V[None, :, None] + e0
        return e.min(axis=0) >= 0

    def _scan(self) -> None:
        """(Re)build the list of visual shapes to draw each frame (everything but floor and board)."""
        p, cid, world = self.world.p, self.world.client, self.world
        self._parts = []
        skip = {world.floor, world.board}
        n = p.getNumBodies(physicsClientId=cid)
        for i in range(n):
            body = p.getBodyUniqueId(i, physicsClientId=cid)
            if body in skip:
                continue
            for v in p.getVisualShapeData(body, physicsClientId=cid):
                link, geom, dims, pos, orn, rgba = v[1], v[2], v[3], v[5], v[6], v[7]
                if rgba[3] <= 0:
                    continue
                if geom == _BOX:
                    faces = _box_faces(dims)
                elif geom == _CYLINDER:
                    faces = _cylinder_faces(dims[0], dims[1])
                elif geom == _MESH:
                    _, verts = p.getMeshData(body, link, physicsClientId=cid)
                    if len(verts) < 4:
                        continue
                    faces = _hull_faces(np.asarray(verts) * np.asarray(dims[:3]))
                    pos, orn = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)  # collision vertices: body frame
                else:  # spheres/capsules/planes are not in armbt's scenes
                    continue
                self._parts.append(_Part(body, link, faces, rgba, pos, orn))
        self._n_bodies = n
        self._inertial = {}
        for part in self._parts:
            if part.body not in self._inertial:
                info = p.getDynamicsInfo(part.body, -1, physicsClientId=cid)
                ipos, iorn = np.asarray(info[3], dtype=float), info[4]
                identity = np.allclose(ipos, 0) and np.allclose(iorn, (0, 0, 0, 1))
                self._inertial[part.body] = (None, None) if identity else (ipos, _quat_matrix(iorn))
        self._links = {}
        for part in self._parts:
            if part.link >= 0:
                self._links.setdefault(part.body, set()).add(part.link)
        self._links = {b: sorted(s) for b, s in self._links.items()}

    def _poses(self) -> dict:
        p, cid = self.world.p, self.world.client
        poses = {}
        bodies = {part.body for part in self._parts}
        for body in bodies:
            # the base pose is its inertial frame; visual frames are relative to the URDF base frame
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            R = _quat_matrix(orn)
            ipos, iR = self._inertial[body]
            if ipos is not None:
                R = R @ iR.T
                pos = np.asarray(pos) - R @ ipos
            poses[(body, -1)] = (np.asarray(pos), R)
        for body, links in self._links.items():
            states = p.getLinkStates(body, links, computeForwardKinematics=1, physicsClientId=cid)
            for link, st in zip(links, states):
                # visual frames are given relative to the URDF link frame (state[4:6])
                poses[(body, link)] = (np.asarray(st[4]), _quat_matrix(st[5]))
        return poses

    # -- per frame ------------------------------------------------------------------------------
    def snapshot(self) -> dict:
        """The body and link poses of the world now: the only PyBullet calls of a frame, so a renderer in
        another thread holds the client's lock for this alone (the twin-backed bus keeps answering)."""
        p, cid = self.world.p, self.world.client
        if p.getNumBodies(physicsClientId=cid) != self._n_bodies:
            self._scan()
        try:
            return self._poses()
        except Exception:  # noqa: BLE001 -- a body was removed (and another added): look again
            self._scan()
            return self._poses()

    def _start_frame(self, poses: dict | None, painted: bool = False, colour_table=None):
        """A frame's start: set up again if the camera changed, the poses (now if None), and copies of the
        background's colour and depth to draw on (``painted``: the background :meth:`render_painted` draws
        on, see :meth:`_painted_background`)."""
        k = self.camera.true_intrinsics
        key = (k.width, k.height, k.fx, k.cx, k.cy, tuple(self.camera.world_from_camera.ravel()))
        if key != self._key:
            self._setup()
        if poses is None:
            poses = self.snapshot()
        rgb, depth = self._painted_background(colour_table) if painted else (self.bg_rgb, self.bg_depth)
        return poses, rgb.copy(), depth.copy()

    def _painted_background(self, colour_table=None) -> tuple[np.ndarray, np.ndarray]:
        """The background's colour through ``colour_table`` (if any) and its depth with 0 where nothing is
        in range (non-finite or at least ``far``): made once per background, range and table."""
        tag = (self.far, None if colour_table is None else colour_table.tobytes())
        made = getattr(self, "_bg_painted", None)
        if made is None or made[0] != tag or made[1] is not self.bg_rgb or made[2] is not self.bg_depth:
            import cv2

            depth = self.bg_depth.copy()
            depth[~np.isfinite(depth) | (depth >= self.far)] = 0.0
            rgb = self.bg_rgb if colour_table is None else cv2.LUT(self.bg_rgb, colour_table[:, None, :])
            for image in (rgb, depth):
                image.setflags(write=False)
            made = self._bg_painted = (tag, self.bg_rgb, self.bg_depth, rgb, depth)
        return made[3], made[4]

    def render(self, poses: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW metres, 0 where nothing is in range) of the world now, or
        as it was at ``poses`` (a :meth:`snapshot`)."""
        poses, rgb, zbuf = self._start_frame(poses)
        Rcw, tcw = self.camera_from_world[:3, :3], self.camera_from_world[:3, 3]
        fx, fy, cx, cy, W, H = self.fx, self.fy, self.cx, self.cy, self.W, self.H
        faces = []  # (mean depth, uv, camera-frame normal, plane offset, colour)
        for part in self._parts:
            pos, R = poses[(part.body, part.link)]
            Rc = Rcw @ R
            Pc = part.verts @ Rc.T + (Rcw @ pos + tcw)
            Nc = part.normals @ Rc.T
            z = Pc[:, 2]
            if (z <= self.near).any():
                continue  # (nothing in armbt's scenes comes this close to the camera)
            uv = np.empty((len(Pc), 2))
            uv[:, 0] = fx * Pc[:, 0] / z + cx
            uv[:, 1] = fy * Pc[:, 1] / z + cy
            d = np.einsum("ij,ij->i", Nc, Pc[part.first])
            front = np.nonzero(d < -1e-9)[0]
            if not len(front):
                continue
            colours = np.minimum(np.floor(part.base[None, :] * self._shade(part.normals[front] @ R.T)[:, None]), 255)
            for f, colour in zip(front, colours):
                a, b = part.starts[f], part.starts[f + 1]
                faces.append((z[a:b].mean(), uv[a:b], Nc[f], d[f], colour.astype(np.uint8)))
        faces.sort(key=lambda f: -f[0])  # far to near
        us = (np.arange(W, dtype=np.float64) - cx) / fx
        vs = (np.arange(H, dtype=np.float64) - cy) / fy
        for _, uv, nc, d, colour in faces:
            umin, vmin = uv.min(axis=0)
            umax, vmax = uv.max(axis=0)
            c0, c1 = max(0, math.ceil(umin)), min(W, math.floor(umax) + 1)
            r0, r1 = max(0, math.ceil(vmin)), min(H, math.floor(vmax) + 1)
            if c1 <= c0 or r1 <= r0:
                continue
            U = np.arange(c0, c1, dtype=np.float64)
            V = np.arange(r0, r1, dtype=np.float64)[:, None]
            # inside: every edge function e_i(u, v) = (u_{i+1} - u_i)(v - v_i) - (v_{i+1} - v_i)(u - u_i)
            # has the sign of the polygon's area (pixel centres exactly on an edge count as inside)
            nxt = np.roll(uv, -1, axis=0)
            ax, ay = nxt[:, 0] - uv[:, 0], nxt[:, 1] - uv[:, 1]
            s = 1.0 if float(np.sum(uv[:, 0] * nxt[:, 1] - nxt[:, 0] * uv[:, 1])) >= 0 else -1.0
            ax, ay = s * ax, s * ay
            e0 = ay * uv[:, 0] - ax * uv[:, 1]
            inside = None
            for i in range(len(uv)):
                e = (ax[i] * V + e0[i]) - ay[i] * U
                inside = e >= 0 if inside is None else inside & (e >= 0)
            # 1/z is affine in the pixel coordinates on a plane: n.(z ray) = d
            inv = (nc[0] / d) * us[c0:c1] + ((nc[1] / d) * vs[r0:r1] + nc[2] / d)[:, None]
            zb = zbuf[r0:r1, c0:c1]
            zf = 1.0 / inv
            draw = inside & (zf < zb) & (inv > 0)
            np.copyto(zb, zf, where=draw, casting="unsafe")
            rgb[r0:r1, c0:c1][draw] = colour
        depth = zbuf
        depth[~np.isfinite(depth) | (depth >= self.far)] = 0.0
        return rgb, depth

    def _packed(self, keys) -> dict:
        """The faces of the parts posed in a snapshot (``keys``: its (body, link) pairs) in one set of
        arrays, for :meth:`render_painted`; built again when the scene's parts change."""
        tag = (id(self._parts), tuple(sorted(keys)))
        if getattr(self, "_pack_tag", None) != tag:
            keys = set(keys)
            parts = [p for p in self._parts if (p.body, p.link) in keys]
            if not parts:
                self._pack, self._pack_tag = {"keys": []}, tag
                return self._pack
            sizes = np.concatenate([np.asarray(p.sizes) for p in parts]).astype(int)
            vertex_part = np.concatenate([np.full(len(p.verts), i) for i, p in enumerate(parts)])
            face_part = np.concatenate([np.full(len(p.sizes), i) for i, p in enumerate(parts)])
            starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
            self._pack = {"verts": np.concatenate([p.verts for p in parts]), "vertex_part": vertex_part,
                          "normals": np.concatenate([p.normals for p in parts]), "face_part": face_part,
                          "sizes": sizes, "starts": starts[:-1], "base": np.stack([p.base for p in parts]),
                          "keys": [(p.body, p.link) for p in parts]}
            self._pack_tag = tag
        return self._pack

    def render_painted(self, poses: dict | None = None, colour_table=None) -> tuple[np.ndarray, np.ndarray]:
        """A cheaper frame for recordings: every front face painted far to near with OpenCV's polygon fill
        (the shapes posed and shaded all at once, then one fill a face, no per-pixel depth test), each
        face's depth its mean. Where convex shapes do not interpenetrate -- the board, blocks and the arm
        seen from above -- it matches :meth:`render` but along edges (a pixel's width); a face that dips
        behind a nearer one it does not cut. With ``poses`` (a :meth:`snapshot`) it makes no PyBullet
        call, so it can run in another thread while the world steps on.

        ``colour_table`` (256 x 3 uint8, a level per channel: a camera's gains) gives the frame with every
        pixel looked up in it: a painted pixel is the background's or a face's one colour, so the table is
        applied to the face colours and, once, to the background, not to each frame's pixels."""
        import cv2

        poses, rgb, zbuf = self._start_frame(poses, painted=True, colour_table=colour_table)
        pack = self._packed(poses)
        if not pack["keys"]:
            return rgb, zbuf
        R = np.stack([poses[key][1] for key in pack["keys"]])  # (parts, 3, 3) world from part
        t = np.stack([poses[key][0] for key in pack["keys"]])
        Rcw, tcw = self.camera_from_world[:3, :3], self.camera_from_world[:3, 3]
        vp, fp = pack["vertex_part"], pack["face_part"]
        world = np.einsum("nij,nj->ni", R[vp], pack["verts"]) + t[vp]
        cam = world @ Rcw.T + tcw
        normals_world = np.einsum("nij,nj->ni", R[fp], pack["normals"])
        normals_cam = normals_world @ Rcw.T
        z = cam[:, 2]
        uv = np.stack([self.fx * cam[:, 0] / z + self.cx, self.fy * cam[:, 1] / z + self.cy], axis=1)
        starts, sizes = pack["starts"], pack["sizes"]
        plane = np.einsum("ij,ij->i", normals_cam, cam[starts])
        depth_of_face = np.add.reduceat(z, starts) / sizes
        near = np.zeros(len(R), bool)
        np.logical_or.at(near, vp, z <= self.near)
        front = np.nonzero((plane < -1e-9) & ~near[fp])[0]
        colours = np.minimum(np.floor(pack["base"][fp[front]] * self._shade(normals_world[front])[:, None]), 255)
        if colour_table is not None:
            colours = colour_table[np.clip(colours, 0, 255).astype(np.intp), np.arange(3)]
        points = np.round(uv * 16.0).astype(np.int32)  # 4 bits of sub-pixel precision
        order = np.argsort(-depth_of_face[front], kind="stable")  # far to near
        # a face's depth as the float32 frame holds it; out of range, it is painted as no return (0), so
        # the frame needs no pass of its own for that (the background's is done once)
        face_depth = depth_of_face[front]
        stored = face_depth.astype(np.float32)
        face_depth = np.where(~np.isfinite(stored) | (stored >= self.far), 0.0, face_depth).tolist()
        colour_list = colours.tolist()
        for i in order.tolist():
            f = front[i]
            polygon = points[starts[f]:starts[f] + sizes[f]]
            cv2.fillConvexPoly(rgb, polygon, colour_list[i], lineType=cv2.LINE_8, shift=4)
            cv2.fillConvexPoly(zbuf, polygon, face_depth[i], lineType=cv2.LINE_8, shift=4)
        return rgb, zbuf
