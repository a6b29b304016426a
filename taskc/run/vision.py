"""Vision: the spec's cameras see AprilTags and publish their poses (noise, latency, dropout).

Output message: :class:`TagObservation` ``(t, camera, tag_id, T_camera_tag, covariance)``: the
pose of a tag's frame (:mod:`taskc.run.tags`: z out of the face) in the *OpenCV camera frame*
(z along the optical axis, x right, y down in the image) at ``t``, the time the image was
taken, and what the source knows of its error (rendered: the PnP's covariance; oracle: None).
It is published ``latency_s`` later.

Two sources with that output, named as such wherever they are used:

* :class:`RenderedVision`: each camera's image is rendered by PyBullet's TinyRenderer at
  the camera's rate, with the tags textured where the spec puts them; a real detector
  (pupil-apriltags) finds their corners and OpenCV's square-PnP gives their poses. Its
  errors are those of rendering + detection (a pose-dependent bias, mm at 0.5 m), plus the
  noise settings when any.
* :class:`OracleVision`: the true pose from the simulation, for every tag the camera could
  see (inside the image, facing the camera, at least ``min_tag_pixels`` wide, not
  occluded: rays from the camera to the tag's centre and corners reach it), plus the
  noise settings. No rendering: for campaigns.

Rendering. The camera's true pose ``T_world_camera`` (its link's pose, the spec's mount,
then the extrinsic error ``E``: ``T_world_link · T_link_camera · E``) gives the OpenGL view
matrix of ``T_world_gl = T_world_camera · diag(1, -1, -1)``. The projection matrix puts the
principal point at the spec's ``(cx, cy)``: TinyRenderer's symmetric frustum centres on
``(W/2 + 1/2, H/2 - 1/2)`` in OpenCV pixel coordinates, so the frustum is shifted by the
difference. The detector's tag frame (x right, y down, z into the tag) is the spec's
turned by π about x.

Pose from corners (rendered). A tag alone on its body in an image: IPPE's two poses of its
square, the better reprojection refined by Levenberg-Marquardt. Several tags of one rigid body
(an object, a gripper, an obstacle: :func:`rigid_bodies`) in one image: one pose
``T_camera_body`` fitted to all their corners, ``c_ik ↦ T_body_i · c_ik`` with ``T_body_i`` the
spec's placement of tag ``i`` relative to the body's first tag, then ``T_camera_i =
T_camera_body · T_body_i`` for each (:meth:`RenderedVision._body_pose`). One 4 cm tag 0.6 m away
is 40 px wide: its tilt moves its corners by a fraction of a pixel (the planar ambiguity), and
IPPE's best fit was measured 2-40 deg off (box flip, table tags); the same tilt over tags
10-20 cm apart moves corners by pixels. Covariance: ``Σ = σ² (JᵀJ)⁻¹`` for ``ξ = (v, ω)`` in
``T_measured = exp(ξ) · T_true`` (camera axes), ``J`` the Jacobian of the corners' projections in
``ξ`` at the fitted pose, ``σ = corner_sigma_px`` per pixel coordinate (:func:`pose_covariance`);
the estimator's joint calibration weighs each image's camera pose by it
(:mod:`taskc.run.calibration`).

Noise (:class:`VisionNoise`), in camera axes, per (camera, tag): a measured pose ``(p, R)``
becomes ``(p + b_p + w_p, exp(b_r + w_r) R)`` where ``w`` is white (a new draw per image)
and ``b`` a slowly varying bias: a first-order Gauss-Markov process of correlation time
``bias_time_s`` (``b ← a b + sqrt(1 - a²) σ n``, ``a = exp(-Δt/τ)``), plus the constant
``bias_position_m`` / ``bias_rotation``. A depth term adds ``σ_z = depth_px · z² / (fx · s)``
along the optical axis (``z`` the tag's depth, ``s`` its size: the error of a corner
localisation of ``depth_px`` pixels). Angles are RMS angles (each axis gets ``σ/√3``).
Dropout: each image independently yields nothing with probability ``dropout``.
"""

from __future__ import annotations

import math
import weakref
from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np
import pinocchio as pin
import pybullet

from taskc.run.sim import Simulation, SimulationError
from taskc.run.tags import BLACK_BITS, FAMILY, IMAGE_BITS, TagDecals, TagPlacement, tag_placements
from taskc.spec.models import Camera

#: OpenGL camera axes in OpenCV camera axes (x right; y up vs down; z backwards vs forwards).
GL_FROM_CV = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))
#: The detector's tag frame (x right, y down, z into the tag) in the spec's (z out of the face).
#: Its corners, in the order pupil-apriltags gives them, are (-s/2, s/2), (s/2, s/2),
#: (s/2, -s/2), (-s/2, -s/2) in that frame (x, y), for a black square of edge s.
DETECTOR_TAG_FROM_SPEC = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))


@dataclass(frozen=True)
class TagObservation:
    """Tag ``tag_id`` seen by ``camera`` (frame ``<robot>/<camera>``) in an image taken at ``t``.

    ``T_camera_tag``: the tag frame in the OpenCV camera frame (z forward, x right, y down).
    ``covariance``: what the detector knows of its own error, the 6 x 6 covariance of ``ξ`` in
    ``T_camera_tag = exp(ξ) · T_true`` (``ξ = (v, ω)``, camera axes: module docstring); None when
    the source does not say (the oracle).
    """

    t: float
    camera: str
    tag_id: int
    T_camera_tag: pin.SE3
    covariance: np.ndarray | None = None


@dataclass(frozen=True)
class VisionNoise:
    """Errors added to every measured tag pose (module docstring for the model); all zero: none.

    Positions in m per camera axis, angles as RMS rotation angles in rad, ``bias_rotation``
    a rotation vector (rad). ``seed`` seeds every draw (noise and dropout), per camera.
    """

    position_sigma_m: float = 0.0
    angle_sigma_rad: float = 0.0
    bias_position_sigma_m: float = 0.0
    bias_angle_sigma_rad: float = 0.0
    bias_time_s: float = 2.0
    bias_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    depth_px: float = 0.0
    latency_s: float = 0.0
    dropout: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in (
            "position_sigma_m",
            "angle_sigma_rad",
            "bias_position_sigma_m",
            "bias_angle_sigma_rad",
            "depth_px",
            "latency_s",
        ):
            if not getattr(self, name) >= 0:
                raise SimulationError(f"VisionNoise.{name} must be >= 0, got {getattr(self, name)}")
        if not self.bias_time_s > 0:
            raise SimulationError(f"VisionNoise.bias_time_s must be > 0, got {self.bias_time_s}")
        if not 0 <= self.dropout <= 1:
            raise SimulationError(
                f"VisionNoise.dropout is a probability in [0, 1], got {self.dropout}"
            )


@dataclass(frozen=True)
class CameraModel:
    """A spec camera: its world frame, intrinsics, rate, clipping, and extrinsic error ``E``."""

    frame: str
    spec: Camera
    extrinsic_error: pin.SE3 = field(default_factory=pin.SE3.Identity)

    @property
    def K(self) -> np.ndarray:
        i = self.spec.intrinsics
        return np.array([[i.fx, 0.0, i.cx], [0.0, i.fy, i.cy], [0.0, 0.0, 1.0]])


def spec_cameras(
    sim: Simulation, extrinsic_errors: dict[str, pin.SE3] | None = None
) -> list[CameraModel]:
    """Every camera of the spec, with ``extrinsic_errors`` (by camera frame name) where given."""
    errors = dict(extrinsic_errors or {})
    cameras = [
        CameraModel(
            f"{robot.name}/{robot.camera.name}",
            robot.camera,
            errors.pop(f"{robot.name}/{robot.camera.name}", pin.SE3.Identity()),
        )
        for robot in sim.world.spec.robots
        if robot.camera is not None
    ]
    if errors:
        raise SimulationError(
            f"extrinsic errors name unknown cameras: {', '.join(sorted(errors))} "
            f"(cameras: {', '.join(c.frame for c in cameras) or 'none'})"
        )
    return cameras


def view_matrix(T_world_camera: pin.SE3) -> list[float]:
    """PyBullet's (column-major OpenGL) view matrix of an OpenCV camera at ``T_world_camera``."""
    T_gl_world = (T_world_camera * GL_FROM_CV).inverse()
    return T_gl_world.homogeneous.flatten(order="F").tolist()


def projection_matrix(camera: Camera) -> list[float]:
    """PyBullet's (column-major OpenGL) projection matrix of ``camera``'s pinhole intrinsics.

    ``P[0,2] = -2 (cx - W/2 - 1/2) / W`` and ``P[1,2] = 2 (cy - H/2 + 1/2) / H`` move
    TinyRenderer's principal point from ``(W/2 + 1/2, H/2 - 1/2)`` to ``(cx, cy)``.
    """
    i, near, far = camera.intrinsics, camera.near, camera.far
    width, height = i.width, i.height
    matrix = np.array(
        [
            [2 * i.fx / width, 0.0, -2 * (i.cx - width / 2 - 0.5) / width, 0.0],
            [0.0, 2 * i.fy / height, 2 * (i.cy - height / 2 + 0.5) / height, 0.0],
            [0.0, 0.0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return matrix.flatten(order="F").tolist()


class _NoiseModel:
    """The errors of :class:`VisionNoise` for one camera: a random stream, a bias state per tag."""

    def __init__(self, noise: VisionNoise, camera_index: int):
        self.noise = noise
        self.rng = np.random.default_rng([noise.seed, camera_index])
        self.bias: dict[int, tuple[float, np.ndarray]] = {}  # tag -> (time of last draw, 6-vector)

    def drop_image(self) -> bool:
        return self.noise.dropout > 0 and bool(self.rng.random() < self.noise.dropout)

    def _sigmas(self, bias: bool) -> np.ndarray:
        noise = self.noise
        position, angle = (
            (noise.bias_position_sigma_m, noise.bias_angle_sigma_rad)
            if bias
            else (noise.position_sigma_m, noise.angle_sigma_rad)
        )
        return np.repeat([position, angle / math.sqrt(3.0)], 3)

    def _bias(self, tag_id: int, t: float) -> np.ndarray:
        """The Gauss-Markov bias of ``tag_id`` at ``t`` (first: a draw of its stationary law)."""
        sigma = self._sigmas(bias=True)
        previous = self.bias.get(tag_id)
        if previous is None:
            value = sigma * self.rng.standard_normal(6)
        else:
            decay = math.exp(-(t - previous[0]) / self.noise.bias_time_s)
            value = decay * previous[1] + math.sqrt(
                1.0 - decay * decay
            ) * sigma * self.rng.standard_normal(6)
        self.bias[tag_id] = (t, value)
        return value

    def perturb(
        self, t: float, tag_id: int, T_camera_tag: pin.SE3, size: float, fx: float
    ) -> pin.SE3:
        noise = self.noise
        error = self._bias(tag_id, t) + self._sigmas(bias=False) * self.rng.standard_normal(6)
        position = T_camera_tag.translation + error[:3] + np.asarray(noise.bias_position_m)
        if noise.depth_px > 0:
            depth = T_camera_tag.translation[2]
            position[2] += noise.depth_px * depth * depth / (fx * size) * self.rng.standard_normal()
        rotation = (
            pin.exp3(error[3:]) @ pin.exp3(np.asarray(noise.bias_rotation)) @ T_camera_tag.rotation
        )
        return pin.SE3(rotation, position)


class _Vision:
    """What both sources share: the cameras' schedule, noise, dropout and latency queue."""

    def __init__(
        self,
        sim: Simulation,
        noise: VisionNoise | None = None,
        extrinsic_errors: dict[str, pin.SE3] | None = None,
    ):
        self.sim = sim
        self.cameras = spec_cameras(sim, extrinsic_errors)
        self.placements: dict[int, TagPlacement] = {
            p.tag_id: p for p in tag_placements(sim.world.spec)
        }
        self._next_frame = [0] * len(self.cameras)  # index n of each camera's next image
        self._pending: deque[tuple[float, TagObservation]] = deque()
        self.noise = noise or VisionNoise()
        self._noise_models = [_NoiseModel(self.noise, k) for k in range(len(self.cameras))]

    def set_noise(self, noise: VisionNoise) -> None:
        """Change the noise settings from now on (a new seed restarts random streams and biases)."""
        if noise.seed != self.noise.seed:
            self._noise_models = [_NoiseModel(noise, k) for k in range(len(self.cameras))]
        for model in self._noise_models:
            model.noise = noise
        self.noise = noise

    def camera_pose(self, camera: CameraModel) -> pin.SE3:
        """True ``T_world_camera`` (extrinsic error included)."""
        return self.sim.frame_pose(camera.frame) * camera.extrinsic_error

    def update(self) -> list[TagObservation]:
        """Take the images due at the simulation's time; return the observations published by now.

        Camera ``k`` takes its ``n``-th image at the first call with ``t >= n / rate_hz``
        (images due while no call came are skipped); an image's observations are published
        ``latency_s`` after ``t``, in the order they were taken.
        """
        t = self.sim.time
        for k, camera in enumerate(self.cameras):
            rate = camera.spec.rate_hz
            if t * rate + 1e-9 < self._next_frame[k]:
                continue
            self._next_frame[k] = math.floor(t * rate + 1e-9) + 1
            noise_model = self._noise_models[k]
            if noise_model.drop_image():
                continue
            for tag_id, T_camera_tag, covariance in self.observations(camera):
                placement = self.placements[tag_id]
                noisy = noise_model.perturb(
                    t, tag_id, T_camera_tag, placement.size, camera.spec.intrinsics.fx
                )
                observation = TagObservation(t, camera.frame, tag_id, noisy, covariance)
                self._pending.append((t + self.noise.latency_s, observation))
        published = []
        while self._pending and self._pending[0][0] <= t + 1e-12:
            published.append(self._pending.popleft()[1])
        return published

    def observe(self, camera: CameraModel) -> list[tuple[int, pin.SE3]]:
        """The tags ``camera`` sees now, ``(tag_id, T_camera_tag)``, without noise or latency."""
        raise NotImplementedError

    def observations(self, camera: CameraModel) -> list[tuple[int, pin.SE3, np.ndarray | None]]:
        """:meth:`observe` with each pose's covariance (:class:`TagObservation`); None here."""
        return [(tag_id, T_camera_tag, None) for tag_id, T_camera_tag in self.observe(camera)]

    def true_tag_pose(self, camera: CameraModel, tag_id: int) -> pin.SE3:
        """True ``T_camera_tag`` of ``tag_id`` in ``camera`` now (ground truth: oracle, tests)."""
        return self.camera_pose(camera).inverse() * self.sim.frame_pose(
            self.placements[tag_id].frame
        )


def _free_detector(detector) -> None:
    """Free a pupil-apriltags detector in the right order: the detector, then its tag families.

    pupil-apriltags 1.0.4's own ``__del__`` frees the families first while the detector
    still points to them, which crashes the process now and then (a use after free); once
    this ran, that ``__del__`` has nothing left to do.
    """
    libc = detector.libc
    libc.apriltag_detector_destroy.restype = None
    libc.apriltag_detector_destroy(detector.tag_detector_ptr)
    for family in detector.tag_families.values():
        libc.tag36h11_destroy.restype = None
        libc.tag36h11_destroy(family)
    detector.tag_detector_ptr = None


@dataclass(frozen=True)
class Window:
    """A rectangle of a camera's image: ``width x height`` pixels from column ``x0``, row ``y0``."""

    x0: int
    y0: int
    width: int
    height: int


def window_camera(camera: Camera, window: Window) -> Camera:
    """``camera`` cut to ``window``: the same optics, the principal point moved by its origin."""
    intrinsics = camera.intrinsics.model_copy(
        update={
            "width": window.width,
            "height": window.height,
            "cx": camera.intrinsics.cx - window.x0,
            "cy": camera.intrinsics.cy - window.y0,
        }
    )
    return camera.model_copy(update={"intrinsics": intrinsics})


@dataclass(frozen=True)
class _TagView:
    """One decoded tag of an image: its corners (px, detector order), its square in the
    detector's tag frame, and its IPPE poses ``T_camera_detector``, best reprojection first."""

    tag_id: int
    corners: np.ndarray
    square: np.ndarray
    solutions: list[pin.SE3]


def _detector_square(size: float) -> np.ndarray:
    """The corners of a black square of edge ``size`` in the detector's tag frame, in its order."""
    half = size / 2
    return np.array(
        [[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]]
    )


def _se3(rvec: np.ndarray, tvec: np.ndarray) -> pin.SE3:
    return pin.SE3(cv2.Rodrigues(rvec)[0], np.asarray(tvec, dtype=float).reshape(3))


def _act(T: pin.SE3, points: np.ndarray) -> np.ndarray:
    return points @ T.rotation.T + T.translation


def _reprojection(points: np.ndarray, pixels: np.ndarray, K: np.ndarray, T: pin.SE3) -> float:
    """RMS distance (px) between ``pixels`` and ``points`` seen from ``T = T_camera_points``."""
    camera = _act(T, points)
    if np.any(camera[:, 2] <= 0):
        return math.inf
    projected = camera @ K.T
    projected = projected[:, :2] / projected[:, 2:]
    return float(np.sqrt(np.mean(np.sum((projected - pixels) ** 2, axis=1))))


def _refined(view: _TagView, K: np.ndarray) -> pin.SE3:
    """A tag alone: its best IPPE pose refined by Levenberg-Marquardt, in the spec's tag frame."""
    best = view.solutions[0]
    rvec, tvec = cv2.solvePnPRefineLM(
        view.square, view.corners, K, None, cv2.Rodrigues(best.rotation)[0],
        best.translation.reshape(3, 1).copy(),
    )
    return _se3(rvec, tvec) * DETECTOR_TAG_FROM_SPEC


def pose_covariance(points: np.ndarray, K: np.ndarray, sigma_px: float) -> np.ndarray:
    """Covariance of a pose fitted to ``points`` (camera frame, m) seen through ``K``, each
    pixel coordinate with an independent error of ``sigma_px``: ``σ² (JᵀJ)⁻¹``, ``J`` the
    Jacobian of the points' projections with respect to ``ξ = (v, ω)`` in ``exp(ξ) · T`` (camera
    axes): per point ``P = (x, y, z)``, ``∂π/∂P · [I₃, -[P]ₓ]`` with ``∂π/∂P = [[fx/z, 0, -fx x/z²],
    [0, fy/z, -fy y/z²]]``. A small tag seen head-on leaves its tilt nearly unconstrained (the
    planar ambiguity): the covariance says so, degrees of tilt and centimetres of camera
    position at 0.6 m, where it is a tenth of a degree at 0.15 m."""
    fx, fy = K[0, 0], K[1, 1]
    J = np.zeros((2 * len(points), 6))
    for k, (x, y, z) in enumerate(points):
        d_pixel = np.array([[fx / z, 0.0, -fx * x / z**2], [0.0, fy / z, -fy * y / z**2]])
        J[2 * k : 2 * k + 2] = d_pixel @ np.hstack([np.eye(3), -pin.skew(np.array([x, y, z]))])
    return sigma_px**2 * np.linalg.inv(J.T @ J)


def rigid_bodies(world, placements: list[TagPlacement]) -> dict[int, tuple[str, pin.SE3]]:
    """Per tag id: its body (the frame name before ``/tag<id>``: an object, a gripper,
    ``env/<obstacle>``) and ``T_body_tag``, its pose relative to the body's first tag (lowest id),
    from the world model (the spec's placements; rigid, so any configuration gives them)."""
    data = world.new_data().data
    pin.framesForwardKinematics(world.model, data, world.initial_configuration())
    poses = {
        p.tag_id: pin.SE3(data.oMf[world.model.getFrameId(p.frame)]) for p in placements
    }
    body_of = {p.tag_id: p.frame.rpartition("/tag")[0] for p in placements}
    reference: dict[str, int] = {}
    for tag_id in sorted(body_of):
        reference.setdefault(body_of[tag_id], tag_id)
    return {
        tag_id: (body, poses[reference[body]].actInv(poses[tag_id]))
        for tag_id, body in body_of.items()
    }


class RenderedVision(_Vision):
    """Tags detected by pupil-apriltags in images rendered by PyBullet's TinyRenderer.

    ``max_hamming``: bit errors accepted in a decoded tag; ``min_decision_margin``: the
    detector's confidence below which a detection is dropped; ``max_ambiguity`` and
    ``ambiguous_angle_rad``: when a detection's pose is ambiguous and dropped
    (:meth:`_ambiguous`; the oracle's noise has no such flips). 1.0, the default, keeps every
    detection. With 0.2 the pick-and-place's rendered trials 11 and 18 (of 20) succeeded
    instead of ending 32-42 mm off, and seed 4 with a 1.2 cm slip dropped the cube 0.2 s into
    the lift: the rule removed its first image, the next (one table tag) locked the joint
    calibration 52 mrad off. Since detections carry their covariance into the calibration
    (``corner_sigma_px``) that run succeeds with the rule too (0.21 mm; VP's replay); the rule
    stays off, its effect on a campaign not measured.

    ``joint_pnp`` (default): tags of one rigid body seen in one image are solved as one pose
    (module docstring); False: each tag on its own. ``corner_sigma_px``: the corner error the
    published covariances assume, 0.5 px: on 125 rendered detections of the box flip (30
    configurations of both arms near their start, tags at 0.4-0.7 m) the normalised errors
    ``ξᵀ Σ⁻¹ ξ`` had a median of 0.39 and none reached the χ²₆ 99.9 % gate (22.5); with 0.2 px,
    7 % did. It is on the cautious side: a far view must not outweigh a near one.

    ``crop`` (default): render and search only the window where a tag can appear, the
    bounding box of every tag facing the camera (its whole image, quiet zone included) padded
    by ``crop_margin_px``, and nothing when no tag is in view. The pixels are those of the
    full image (the window's projection is the same camera's, cut), so the detections are
    the same at a fraction of the cost: TinyRenderer's time grows with the pixels drawn.
    """

    def __init__(
        self,
        sim: Simulation,
        noise: VisionNoise | None = None,
        extrinsic_errors: dict[str, pin.SE3] | None = None,
        max_hamming: int = 0,
        min_decision_margin: float = 20.0,
        crop: bool = True,
        crop_margin_px: int = 16,
        max_ambiguity: float = 1.0,
        ambiguous_angle_rad: float = math.radians(5.0),
        joint_pnp: bool = True,
        corner_sigma_px: float = 0.5,
    ):
        super().__init__(sim, noise, extrinsic_errors)
        if not self.cameras:
            raise SimulationError(
                f"spec `{sim.world.spec.name}` has no camera: rendered vision needs one "
                "(robots[].camera), or use the oracle vision"
            )
        self.decals = TagDecals(sim.client, list(self.placements.values()))
        import pupil_apriltags

        self.detector = pupil_apriltags.Detector(families=FAMILY, nthreads=1, quad_decimate=1.0)
        weakref.finalize(self, _free_detector, self.detector)
        self.max_hamming, self.min_decision_margin = max_hamming, min_decision_margin
        self.crop, self.crop_margin_px = crop, crop_margin_px
        self.max_ambiguity, self.ambiguous_angle_rad = max_ambiguity, ambiguous_angle_rad
        self.joint_pnp, self.corner_sigma_px = joint_pnp, corner_sigma_px
        self.bodies = rigid_bodies(sim.world, list(self.placements.values()))

    def render(self, camera: CameraModel, window: Window | None = None) -> np.ndarray:
        """The grey image now (``H x W`` uint8; ``window`` only if given), tags in place."""
        self.decals.place(self.sim.frame_pose)
        spec = camera.spec if window is None else window_camera(camera.spec, window)
        width, height = spec.intrinsics.width, spec.intrinsics.height
        _, _, rgba, _, _ = pybullet.getCameraImage(
            width,
            height,
            view_matrix(self.camera_pose(camera)),
            projection_matrix(spec),
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            shadow=0,
            physicsClientId=self.sim.client,
        )
        rgb = np.reshape(rgba, (height, width, 4))[:, :, :3].astype(np.float32)
        return (rgb @ np.array([0.299, 0.587, 0.114], dtype=np.float32)).astype(np.uint8)

    def tag_window(self, camera: CameraModel) -> Window | None:
        """The window of the image where tags facing the camera appear (padded); None if none.

        A tag partly behind the camera's near plane gives the whole image.
        """
        i, near = camera.spec.intrinsics, camera.spec.near
        T_camera_world = self.camera_pose(camera).inverse()
        low, high = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
        for placement in self.placements.values():
            T_camera_tag = T_camera_world * self.sim.frame_pose(placement.frame)
            if T_camera_tag.rotation[:, 2] @ T_camera_tag.translation >= 0:
                continue  # seen from behind
            half = placement.size * IMAGE_BITS / BLACK_BITS / 2
            corners = np.array(
                [[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]]
            )
            points = corners @ T_camera_tag.rotation.T + T_camera_tag.translation
            if np.all(points[:, 2] <= near):
                continue
            if np.any(points[:, 2] <= near):
                return Window(0, 0, i.width, i.height)
            pixels = points @ camera.K.T
            pixels = pixels[:, :2] / pixels[:, 2:]
            low, high = np.minimum(low, pixels.min(axis=0)), np.maximum(high, pixels.max(axis=0))
        if not np.all(np.isfinite(low)):
            return None  # no tag faces the camera in front of it
        margin = self.crop_margin_px
        x0, y0 = max(math.floor(low[0]) - margin, 0), max(math.floor(low[1]) - margin, 0)
        x1 = min(math.ceil(high[0]) + margin, i.width)
        y1 = min(math.ceil(high[1]) + margin, i.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return Window(x0, y0, x1 - x0, y1 - y0)

    def detect(
        self, camera: CameraModel, image: np.ndarray, window: Window | None = None
    ) -> list[tuple[int, pin.SE3]]:
        """Known tags found in ``image`` (the ``window`` if given): ``(tag_id, T_camera_tag)``.

        Poses are of the spec's tag frame in the OpenCV camera frame. pupil-apriltags finds
        the corners; each tag's pose is OpenCV's IPPE for squares (both solutions of the planar
        ambiguity, none kept when they fit alike: :meth:`_ambiguous`). A tag alone on its body
        in the image keeps the better reprojection, refined by Levenberg-Marquardt on its four
        corners. Tags of one rigid body seen together are solved as one (:meth:`_body_pose`).
        (pupil-apriltags' own pose estimate prints to standard output when it meets the
        ambiguity, which would corrupt a run's JSON output.)
        """
        return [(tag, T) for tag, T, _ in self.detect_with_covariance(camera, image, window)]

    def detect_with_covariance(
        self, camera: CameraModel, image: np.ndarray, window: Window | None = None
    ) -> list[tuple[int, pin.SE3, np.ndarray]]:
        """:meth:`detect`, each pose with its covariance: :func:`pose_covariance` of the corners
        it was fitted to (its own, or its body's in that image), ``corner_sigma_px`` each."""
        K = (
            camera
            if window is None
            else CameraModel(camera.frame, window_camera(camera.spec, window))
        ).K
        views: list[_TagView] = []
        for detection in self.detector.detect(image, estimate_tag_pose=False):
            placement = self.placements.get(detection.tag_id)
            if (
                placement is None
                or detection.hamming > self.max_hamming
                or detection.decision_margin < self.min_decision_margin
            ):
                continue
            corners = np.asarray(detection.corners, dtype=np.float64)
            square = _detector_square(placement.size)
            count, rvecs, tvecs, errors = cv2.solvePnPGeneric(
                square, corners, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
            )
            if count == 0:
                continue
            order = np.argsort(np.ravel(errors))
            if count > 1 and self._ambiguous(
                np.ravel(errors)[order], [rvecs[k] for k in order[:2]]
            ):
                continue
            solutions = [_se3(rvecs[k], tvecs[k]) for k in order]
            views.append(_TagView(detection.tag_id, corners, square, solutions))
        poses: dict[int, tuple[pin.SE3, np.ndarray]] = {}
        for body in dict.fromkeys(self.bodies[v.tag_id][0] for v in views):
            group = [v for v in views if self.bodies[v.tag_id][0] == body]
            if self.joint_pnp and len(group) > 1:
                poses.update(self._body_pose(group, K))
                continue
            for view in group:
                T_camera_tag = _refined(view, K)
                points = _act(T_camera_tag * DETECTOR_TAG_FROM_SPEC, view.square)
                poses[view.tag_id] = (T_camera_tag, self._covariance(points, K))
        return [(v.tag_id, *poses[v.tag_id]) for v in views]

    def _covariance(self, points: np.ndarray, K: np.ndarray) -> np.ndarray:
        return pose_covariance(points, K, self.corner_sigma_px)

    def _body_pose(
        self, group: list[_TagView], K: np.ndarray
    ) -> dict[int, tuple[pin.SE3, np.ndarray]]:
        """``T_camera_tag`` of tags of one rigid body seen in one image, from one PnP.

        Every corner ``c`` of every tag ``i`` is a point of the body, ``T_body_i · c`` (the
        spec's relative placements, :func:`rigid_bodies`): one pose ``T_camera_body`` is fitted
        to all of them. It starts from whichever IPPE solution of whichever tag, carried to the
        body (``T_camera_i · T_body_i⁻¹``), reprojects all the corners best, and is refined by
        Levenberg-Marquardt on all of them; each tag's pose is then ``T_camera_body · T_body_i``.
        The points span the body (tags 10-20 cm apart on a table, or on faces at right angles),
        not one tag's 4 cm square, so a mirrored pose that fits one tag's corners within a
        fraction of a pixel does not fit the others, and the out-of-plane rotation an IPPE fit
        of one small tag misses by 2-40 deg at 0.6 m is fixed by the whole spread.
        """
        T_body = {v.tag_id: self.bodies[v.tag_id][1] * DETECTOR_TAG_FROM_SPEC for v in group}
        points = np.vstack([_act(T_body[v.tag_id], v.square) for v in group])
        pixels = np.vstack([v.corners for v in group])
        starts = [s * T_body[v.tag_id].inverse() for v in group for s in v.solutions]
        start = min(starts, key=lambda T: _reprojection(points, pixels, K, T))
        rvec, tvec = cv2.solvePnPRefineLM(
            points, pixels, K, None, cv2.Rodrigues(start.rotation)[0],
            start.translation.reshape(3, 1).copy(),
        )
        T_camera_body = _se3(rvec, tvec)
        covariance = self._covariance(_act(T_camera_body, points), K)
        return {
            v.tag_id: (T_camera_body * T_body[v.tag_id] * DETECTOR_TAG_FROM_SPEC, covariance)
            for v in group
        }

    def _ambiguous(self, errors: np.ndarray, rvecs: list[np.ndarray]) -> bool:
        """Whether the planar pose ambiguity leaves the tag's orientation undecided.

        IPPE gives the two poses of a square that fit its corners (a view and its mirror about
        the line of sight); ``errors`` are their reprojection errors, best first. When the
        second fits nearly as well (``errors[0] / errors[1] > max_ambiguity``) and the two
        differ by more than ``ambiguous_angle_rad``, the corners cannot tell which is true: a
        far or head-on view, where the best fit was measured 22-82 deg off (pick-and-place,
        0.3-0.5 m). Such a detection is dropped rather than trusted.
        """
        if errors[1] <= 0 or errors[0] / errors[1] <= self.max_ambiguity:
            return False
        first, second = (cv2.Rodrigues(r)[0] for r in rvecs)
        return float(np.linalg.norm(pin.log3(first.T @ second))) > self.ambiguous_angle_rad

    def observe(self, camera: CameraModel) -> list[tuple[int, pin.SE3]]:
        """The tags detected in ``camera``'s image now (see the class docstring for ``crop``)."""
        return [(tag_id, T) for tag_id, T, _ in self.observations(camera)]

    def observations(self, camera: CameraModel) -> list[tuple[int, pin.SE3, np.ndarray]]:
        """:meth:`observe` with the covariances of the poses (:meth:`detect_with_covariance`)."""
        if not self.crop:
            return self.detect_with_covariance(camera, self.render(camera))
        window = self.tag_window(camera)
        if window is None or min(window.width, window.height) < MIN_DETECTION_WINDOW_PX:
            return []  # nothing a detector can decode (and pupil-apriltags crashes on slivers of images)
        image = np.ascontiguousarray(self.render(camera, window))
        return self.detect_with_covariance(camera, image, window)


#: Smallest image window handed to the detector (px): a tag narrower than this is not decoded.
MIN_DETECTION_WINDOW_PX = 16


class OracleVision(_Vision):
    """True tag poses of the tags a camera could see, plus the noise settings; no rendering.

    A tag is seen when its black square is inside the image (with ``margin_px``), in front
    of the camera within its clipping range, at most ``max_view_angle_rad`` from facing it,
    its shortest projected edge at least ``min_tag_pixels`` long, and not occluded. The
    defaults follow the compiler's visibility prediction (:mod:`taskc.control.visibility`:
    facing, frustum, 15 px, occlusion), so that a segment compiled to visual servoing is
    seen at run time: a grazing view is refused by its foreshortened edge, and 85° (not
    75°) because rendering + detection finds a 4 cm tag at 80° from 12 cm (box flip, seed 5).
    """

    def __init__(
        self,
        sim: Simulation,
        noise: VisionNoise | None = None,
        extrinsic_errors: dict[str, pin.SE3] | None = None,
        min_tag_pixels: float = 15.0,
        max_view_angle_rad: float = math.radians(85.0),
        margin_px: float = 2.0,
    ):
        super().__init__(sim, noise, extrinsic_errors)
        self.min_tag_pixels, self.max_view_angle_rad, self.margin_px = (
            min_tag_pixels,
            max_view_angle_rad,
            margin_px,
        )

    def observe(self, camera: CameraModel) -> list[tuple[int, pin.SE3]]:
        """The true poses of the tags ``camera`` could see now (see :meth:`visible`)."""
        T_world_camera = self.camera_pose(camera)
        seen = []
        for tag_id, placement in self.placements.items():
            T_world_tag = self.sim.frame_pose(placement.frame)
            T_camera_tag = T_world_camera.inverse() * T_world_tag
            if self.visible(camera, T_world_camera, T_camera_tag, placement.size):
                seen.append((tag_id, T_camera_tag))
        return seen

    def visible(
        self, camera: CameraModel, T_world_camera: pin.SE3, T_camera_tag: pin.SE3, size: float
    ) -> bool:
        """Whether a tag of edge ``size`` at ``T_camera_tag`` is detected (class docstring)."""
        half = size / 2
        corners = np.array(
            [[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]]
        )
        points = corners @ T_camera_tag.rotation.T + T_camera_tag.translation
        spec = camera.spec
        if np.any(points[:, 2] < spec.near) or np.any(points[:, 2] > spec.far):
            return False
        to_tag = T_camera_tag.translation / np.linalg.norm(T_camera_tag.translation)
        if -to_tag @ T_camera_tag.rotation[:, 2] < math.cos(self.max_view_angle_rad):
            return False
        pixels = points @ camera.K.T
        pixels = pixels[:, :2] / pixels[:, 2:]
        i, margin = spec.intrinsics, self.margin_px
        if (
            np.any(pixels < margin)
            or np.any(pixels[:, 0] > i.width - 1 - margin)
            or np.any(pixels[:, 1] > i.height - 1 - margin)
        ):
            return False
        edges = np.linalg.norm(pixels - np.roll(pixels, 1, axis=0), axis=1)
        if edges.min() < self.min_tag_pixels:
            return False
        return self._unoccluded(camera, T_world_camera, T_camera_tag, corners)

    def _unoccluded(
        self, camera: CameraModel, T_world_camera: pin.SE3, T_camera_tag: pin.SE3,
        corners: np.ndarray,
    ) -> bool:
        """Nothing lies between the camera and the tag's centre and (slightly inset) corners.

        Rays go from each point, lifted 1 mm off the tag's face towards the camera, to the
        camera: the first thing a ray meets hides the point, the camera's own link included
        (a camera is mounted outside its link's geometry, and the renderer draws that link).
        """
        T_world_tag = T_world_camera * T_camera_tag
        points = (
            np.vstack([np.zeros(3), 0.9 * corners]) @ T_world_tag.rotation.T
            + T_world_tag.translation
        )
        origin = T_world_camera.translation
        towards = (origin - points) / np.linalg.norm(origin - points, axis=1, keepdims=True)
        starts = points + 1e-3 * towards
        results = pybullet.rayTestBatch(
            starts.tolist(), [origin.tolist()] * len(starts), physicsClientId=self.sim.client
        )
        return all(body < 0 for body, *_rest in results)
