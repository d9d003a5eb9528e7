"""Calibrated stereo rig: intrinsics, extrinsics, rectification and projection (ERG sec. IV).

A `StereoRig` holds what OpenCV's `cv2.stereoCalibrate` produces (K1, D1, K2, D2, R, T, image
size) plus the pose of the left camera in a world frame. Conventions:

- Camera frames follow OpenCV: x right, y down, z forward (the viewing direction); pixel
  coordinates have the centre of the top-left pixel at (0, 0).
- `R, T` map a point from the left camera frame to the right one: `X2 = R @ X1 + T` (metres).
- `T_world_left` (4x4) maps left-camera coordinates to the world: `Xw = Rwl @ X1 + twl`. It is the
  identity for a user's own pair, so "world" is then the left camera frame.

From MuJoCo (`from_mujoco`): MuJoCo cameras look along their -z axis with +y up, so the
OpenCV frame is the MuJoCo camera frame rotated by diag(1, -1, -1). A `fovy` camera renders with
square pixels, `f = (H / 2) / tan(fovy / 2)` for both axes and the principal point at the image
centre, `((W - 1) / 2, (H - 1) / 2)` in pixel-centre coordinates (OpenGL maps the optical axis
to the window's centre, between pixels for even sizes). Cameras given by `sensorsize`/`focal`
intrinsics and orthographic cameras are refused (ValueError): the scenes use `fovy`.

YAML (`to_yaml`/`from_yaml`): OpenCV `cv2.FileStorage` layout with matrices `K1, D1, K2, D2, R,
T` and integers `image_width`, `image_height`; `M1`/`M2` are accepted for `K1`/`K2` (the
names OpenCV's stereo_calib sample writes) and an optional `T_world_left` is read and written.
"""

from __future__ import annotations

import dataclasses
import functools
import os

import numpy as np

from mjxgrasp.errors import InputError, MissingInput, user_input

_FLIP = np.diag([1.0, -1.0, -1.0])  # MuJoCo camera frame (-z forward, y up) <-> OpenCV frame


def _as(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.size == int(np.prod(shape)) and a.shape != shape:
        a = a.reshape(shape)
    if a.shape != shape:
        raise ValueError(f"calibration field {name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"calibration field {name} contains NaN or inf")
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class StereoRig:
    """A calibrated stereo pair.

    Fields:
      K1, K2: (3, 3) camera matrices of the left and right camera, pixels.
      D1, D2: (5,) distortion coefficients (k1, k2, p1, p2, k3), OpenCV model; zeros for MuJoCo.
      R: (3, 3) rotation, left camera frame -> right camera frame.
      T: (3,) translation in metres, `X2 = R @ X1 + T`.
      image_size: (width, height) in pixels, the size both images must have.
      T_world_left: (4, 4) pose of the left camera in the world (left-camera -> world).
    """

    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    image_size: tuple[int, int]
    T_world_left: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))

    def __post_init__(self):
        put = functools.partial(object.__setattr__, self)
        put("K1", _as("K1", self.K1, (3, 3)))
        put("K2", _as("K2", self.K2, (3, 3)))
        d1 = np.asarray(self.D1, dtype=np.float64).ravel()
        d2 = np.asarray(self.D2, dtype=np.float64).ravel()
        for name, d in (("D1", d1), ("D2", d2)):
            if d.size not in (0, 4, 5, 8, 12, 14):
                raise ValueError(f"calibration field {name} must have 0, 4, 5, 8, 12 or 14 entries, got {d.size}")
            if not np.all(np.isfinite(d)):
                raise ValueError(f"calibration field {name} contains NaN or inf")
        put("D1", d1 if d1.size else np.zeros(5))
        put("D2", d2 if d2.size else np.zeros(5))
        put("R", _as("R", self.R, (3, 3)))
        put("T", _as("T", self.T, (3,)))
        put("T_world_left", _as("T_world_left", self.T_world_left, (4, 4)))
        try:
            w, h = (int(v) for v in self.image_size)
        except (TypeError, ValueError):
            raise ValueError(f"image_size must be (width, height), got {self.image_size!r}") from None
        if w <= 0 or h <= 0:
            raise ValueError(f"image_size must be positive, got {(w, h)}")
        put("image_size", (w, h))
        for name, k in (("K1", self.K1), ("K2", self.K2)):
            if k[0, 0] <= 0 or k[1, 1] <= 0 or abs(k[2, 2] - 1.0) > 1e-9:
                raise ValueError(f"calibration field {name} is not a camera matrix (fx, fy > 0, K[2,2] = 1)")
        if abs(np.linalg.det(self.R) - 1.0) > 1e-4 or not np.allclose(self.R @ self.R.T, np.eye(3), atol=1e-4):
            raise ValueError("calibration field R is not a rotation matrix")
        if np.linalg.norm(self.T) < 1e-9:
            raise ValueError("calibration field T is zero: the two cameras coincide (no baseline)")

    # ---------------------------------------------------------------- geometry
    @property
    def width(self) -> int:
        return self.image_size[0]

    @property
    def height(self) -> int:
        return self.image_size[1]

    @property
    def baseline(self) -> float:
        """Distance between the camera centres, metres."""
        return float(np.linalg.norm(self.T))

    @property
    def P1(self) -> np.ndarray:
        """(3, 4) projection of the left camera, left-camera frame -> left pixels."""
        return self.K1 @ np.hstack([np.eye(3), np.zeros((3, 1))])

    @property
    def P2(self) -> np.ndarray:
        """(3, 4) projection of the right camera, left-camera frame -> right pixels."""
        return self.K2 @ np.hstack([self.R, self.T[:, None]])

    @property
    def left_centre_world(self) -> np.ndarray:
        """(3,) centre of the left camera in the world frame (the primitives' viewpoint)."""
        return self.T_world_left[:3, 3].copy()

    @property
    def fundamental(self) -> np.ndarray:
        """(3, 3) fundamental matrix F with `x2^T F x1 = 0` (pixels, no distortion)."""
        t = self.T
        tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
        F = np.linalg.inv(self.K2).T @ tx @ self.R @ np.linalg.inv(self.K1)
        return F / np.linalg.norm(F)

    def left_to_world(self, X: np.ndarray) -> np.ndarray:
        """(N, 3) points from the left camera frame to the world frame (directions: `rotate_to_world`)."""
        X = np.asarray(X, dtype=np.float64)
        return X @ self.T_world_left[:3, :3].T + self.T_world_left[:3, 3]

    def rotate_to_world(self, V: np.ndarray) -> np.ndarray:
        """(N, 3) directions from the left camera frame to the world frame."""
        return np.asarray(V, dtype=np.float64) @ self.T_world_left[:3, :3].T

    def world_to_left(self, Xw: np.ndarray) -> np.ndarray:
        Xw = np.asarray(Xw, dtype=np.float64)
        Rwl, twl = self.T_world_left[:3, :3], self.T_world_left[:3, 3]
        return (Xw - twl) @ Rwl

    def project(self, X_left: np.ndarray, camera: str = "left", distort: bool = True) -> np.ndarray:
        """Project (N, 3) points given in the left camera frame to (N, 2) pixels of `camera`."""
        import cv2

        X = np.asarray(X_left, dtype=np.float64).reshape(-1, 3)
        if camera == "left":
            rvec, tvec, K, D = np.zeros(3), np.zeros(3), self.K1, self.D1
        elif camera == "right":
            rvec, tvec, K, D = cv2.Rodrigues(self.R)[0].ravel(), self.T, self.K2, self.D2
        else:
            raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
        px, _ = cv2.projectPoints(X, rvec, tvec, K, D if distort else np.zeros(5))
        return px.reshape(-1, 2)

    def backproject(self, xy: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Left pixels (N, 2) with z-depth (N,) in metres -> (N, 3) points in the left camera frame.

        Ignores distortion (exact for rendered images)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        z = np.asarray(depth, dtype=np.float64).reshape(-1)
        K = self.K1
        x = (xy[:, 0] - K[0, 2]) / K[0, 0]
        y = (xy[:, 1] - K[1, 2]) / K[1, 1]
        return np.stack([x * z, y * z, z], axis=1)

    @functools.cached_property
    def rectification(self) -> dict:
        """`cv2.stereoRectify` output (R1, R2, P1, P2, Q), zero disparity at infinity, alpha=-1.

        Rectified frames are rotations of the camera frames (`Xr1 = R1 @ X1`); P1, P2 are their
        3x4 projections with identical intrinsics. Horizontal rigs only (ValueError otherwise).
        """
        import cv2

        R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(
            self.K1, self.D1, self.K2, self.D2, self.image_size, self.R, self.T.reshape(3, 1),
            flags=cv2.CALIB_ZERO_DISPARITY, alpha=-1,
        )
        if abs(P2[1, 3]) > abs(P2[0, 3]):
            raise ValueError("vertical stereo rigs are not supported: the baseline must be mostly along the image x axis")
        return {"R1": R1, "R2": R2, "P1": P1, "P2": P2, "Q": Q}

    def rectify_points(self, xy: np.ndarray, camera: str) -> np.ndarray:
        """(N, 2) pixels of `camera` -> (N, 2) rectified pixels (undistorted, row-aligned)."""
        import cv2

        rect = self.rectification
        if camera == "left":
            K, D, Rr, P = self.K1, self.D1, rect["R1"], rect["P1"]
        elif camera == "right":
            K, D, Rr, P = self.K2, self.D2, rect["R2"], rect["P2"]
        else:
            raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 1, 2)
        if pts.shape[0] == 0:
            return np.zeros((0, 2))
        return cv2.undistortPoints(pts, K, D, R=Rr, P=P).reshape(-1, 2)

    # ---------------------------------------------------------------- construction / IO
    @classmethod
    def from_mujoco(cls, model, data=None, left: str = "left", right: str = "right",
                    width: int = 640, height: int = 480) -> "StereoRig":
        """The rig of two MuJoCo cameras, rendered at width x height (world = MuJoCo world)."""
        import mujoco

        if data is None:
            data = mujoco.MjData(model)
            mujoco.mj_forward(model, data)
        Ks, poses = [], []
        for name in (left, right):
            cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if cid < 0:
                raise ValueError(f"model has no camera named {name!r}")
            if int(model.cam_projection[cid]) != 0:
                raise ValueError(f"camera {name!r} is orthographic; only perspective cameras are supported")
            if np.any(model.cam_sensorsize[cid] > 0):
                raise ValueError(f"camera {name!r} uses sensorsize/focal intrinsics; only fovy cameras are supported")
            f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cid]) / 2.0)
            Ks.append(np.array([[f, 0, (width - 1) / 2.0], [0, f, (height - 1) / 2.0], [0, 0, 1.0]]))
            Rw = data.cam_xmat[cid].reshape(3, 3) @ _FLIP  # OpenCV camera -> world
            poses.append((Rw, data.cam_xpos[cid].copy()))
        (Rl, tl), (Rr, tr) = poses
        R = Rr.T @ Rl
        T = Rr.T @ (tl - tr)
        Twl = np.eye(4)
        Twl[:3, :3], Twl[:3, 3] = Rl, tl
        return cls(Ks[0], np.zeros(5), Ks[1], np.zeros(5), R, T, (width, height), Twl)

    def to_yaml(self, path: str | os.PathLike) -> None:
        """Write the OpenCV FileStorage YAML layout (readable by plain cv2.FileStorage)."""
        import cv2

        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
        if not fs.isOpened():
            raise ValueError(f"cannot open {path} for writing")
        fs.write("image_width", int(self.width))
        fs.write("image_height", int(self.height))
        fs.write("K1", self.K1)
        fs.write("D1", self.D1.reshape(1, -1))
        fs.write("K2", self.K2)
        fs.write("D2", self.D2.reshape(1, -1))
        fs.write("R", self.R)
        fs.write("T", self.T.reshape(3, 1))
        fs.write("T_world_left", self.T_world_left)
        fs.release()

    @classmethod
    def from_yaml(cls, path: str | os.PathLike) -> "StereoRig":
        """Read an OpenCV FileStorage YAML/XML calibration (see module docstring for the names)."""
        import cv2

        if not os.path.exists(path):
            raise MissingInput(f"calibration file not found: {path}")
        if os.path.isdir(path):
            raise InputError(f"calibration {path} is a directory, not a file")
        bad = f"cannot parse calibration file {path} (OpenCV FileStorage YAML expected)"
        try:
            fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        except (cv2.error, SystemError):  # OpenCV raises these for text it cannot parse
            raise InputError(bad) from None
        if not fs.isOpened():
            raise InputError(bad)
        try:
            def mat(*names, required=True):
                for n in names:
                    node = fs.getNode(n)
                    if not node.empty():
                        m = node.mat()
                        if m is None:  # a plain sequence instead of !!opencv-matrix
                            m = np.array([node.at(i).real() for i in range(node.size())])
                        return m
                if required:
                    raise InputError(f"calibration {path} is missing field {names[0]}")
                return None

            def integer(name):
                node = fs.getNode(name)
                return None if node.empty() else int(node.real())

            w, h = integer("image_width"), integer("image_height")
            if w is None or h is None:
                size = mat("image_size", required=False)
                if size is None:
                    missing = "image_width" if w is None else "image_height"
                    raise InputError(f"calibration {path} is missing field {missing} (or image_size)")
                w, h = (int(v) for v in np.ravel(size)[:2])
            twl = mat("T_world_left", required=False)
            fields = dict(K1=mat("K1", "M1"), D1=mat("D1"), K2=mat("K2", "M2"), D2=mat("D2"),
                          R=mat("R"), T=mat("T"), image_size=(w, h),
                          T_world_left=np.eye(4) if twl is None else twl)
            with user_input(f"calibration {path}: "):  # the rig's checks of the file's fields
                return cls(**fields)
        except (cv2.error, SystemError, TypeError):
            raise InputError(bad) from None
        finally:
            fs.release()
