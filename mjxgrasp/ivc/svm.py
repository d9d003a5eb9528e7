"""Grasp-point classifier: an SVM trained with optax, and the patch probability map (IVC sec. 5).

Two stages live here, both small: a generic binary SVM (`make_linear_svm`, `make_rff_svm`,
`decision_function`, `predict_proba`, `save_model` / `load_model`) and the grasp-point model
that applies it to shape-context patch features (`GraspPointModel`, `grasp_probability`,
`probability_at`, `local_maxima`, `load_default_model`). Nothing here renders or imports
the simulator: the training set is made in `mjxgrasp.ivc.render_views` (objects in `ivc.families`,
labels in `ivc.labels`, training in `ivc.train`).

Choices where the paper is silent (it trains "an SVM" on the database of Saxena et al.):
- Objective, primal, as scikit-learn's `LinearSVC`: 0.5 |w|^2 + C sum_i c_i L(y_i f(x_i)),
  y in {-1, +1}, `L` the squared hinge max(0, 1 - m)^2 (default; smooth, so L-BFGS converges)
  or the hinge max(0, 1 - m). The intercept is not penalised. The objective is divided by
  C n for conditioning (same minimiser). Minimised full batch with `optax.lbfgs` (backtracking
  line search) for a fixed number of steps: deterministic, no learning rate to tune. Rows
  (weight 0) and feature columns (zeros) are padded to powers of two, so problems of
  similar size share one compiled program.
- Kernels: linear, or an RBF kernel exp(-gamma |x - x'|^2) approximated by D random Fourier
  features (Rahimi and Recht 2007): phi(x) = sqrt(2 / D) cos(W x + b), W ~ N(0, 2 gamma),
  b ~ U(0, 2 pi), drawn from the `jax.random` key given to `fit`. gamma defaults to 1 / F,
  scikit-learn's `gamma='scale'` for standardised features.
- Features are standardised with the training rows' mean and standard deviation (a constant
  feature gets scale 1).
- Class weights: 'balanced' (default) gives class k the weight n / (2 n_k), as scikit-learn;
  'none' gives 1; or an explicit (w_negative, w_positive).
- Probabilities: Platt scaling, p = sigmoid(a f + b) on the SVM margin f, fitted (Newton's
  method on the log loss with Platt's smoothed targets, Lin et al. 2007; float64 on the host)
  on held-out rows: a `calibration_fraction` of the training data set aside before the SVM
  is fitted, chosen by group (e.g. by object) when `groups` is given, else by row (the SVM
  then trains on the rest only); with fraction 0 it is fitted on the training margins.
  The SVM is trained with balanced weights while Platt scaling sees the real class ratio,
  so p reflects the base rate of the calibration rows; `predict` uses the margin sign
  (f >= 0), not p >= 0.5.
- A model file is one `.npz`: the arrays plus a JSON header (`format`, `version`, the
  `SVMConfig`, free metadata). Loading checks all of it; a bad file is a `ValueError`
  naming the file.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from collections.abc import Callable, Mapping
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from mjxgrasp.errors import InputError
from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.types import Array, _pytree, static

FORMAT = "mjxgrasp.ivc.svm"
VERSION = 1
DEFAULT_MODEL_PATH = pathlib.Path(__file__).parent / "data" / "grasp_svm.npz"
_PLATT_STEPS = 50  # Newton iterations (converges in < 10)
_BACKTRACK_STEPS = 20
_MIN_ROWS = 1024  # smallest padded training buffer (rows)
_MIN_COLS = 64  # smallest padded feature buffer (columns)
_MIN_PREDICT_ROWS = 256  # smallest padded buffer of patches to classify
_MIN_SCALE = 1e-6  # feature standard deviations below this count as constant


@dataclasses.dataclass(frozen=True)
class SVMConfig:
    """How an SVM is trained (hashable; stored with the model).

    Fields (units in brackets):
      kernel: 'linear' or 'rff' (random-Fourier-feature approximation of the RBF kernel).
      C: [1] inverse regularisation strength, as scikit-learn's C.
      loss: 'squared_hinge' or 'hinge'.
      class_weight: 'balanced', 'none' or (w_negative, w_positive).
      n_components: [features] D, random Fourier features ('rff' only; 0 for 'linear').
      gamma: [1 / standardised feature^2] RBF width ('rff' only); None means 1 / F.
      steps: [iterations] L-BFGS iterations of the SVM objective.
      calibration_fraction: [1] share of the rows (or groups) held out for Platt scaling.
    """

    kernel: str = "linear"
    C: float = 1.0
    loss: str = "squared_hinge"
    class_weight: str | tuple[float, float] = "balanced"
    n_components: int = 0
    gamma: float | None = None
    steps: int = 300
    calibration_fraction: float = 0.2

    def __post_init__(self):
        if self.kernel not in ("linear", "rff"):
            raise ValueError(f"kernel must be 'linear' or 'rff', got {self.kernel!r}")
        if self.loss not in ("squared_hinge", "hinge"):
            raise ValueError(f"loss must be 'squared_hinge' or 'hinge', got {self.loss!r}")
        if not self.C > 0:
            raise ValueError(f"C must be > 0, got {self.C}")
        cw = self.class_weight
        if isinstance(cw, (list, tuple)):
            cw = tuple(float(v) for v in cw)
            if len(cw) != 2 or not all(v > 0 for v in cw):
                raise ValueError(f"class_weight pair must be two positive numbers, got {self.class_weight!r}")
            object.__setattr__(self, "class_weight", cw)
        elif cw not in ("balanced", "none"):
            raise ValueError(f"class_weight must be 'balanced', 'none' or a pair, got {cw!r}")
        if self.kernel == "rff" and self.n_components < 1:
            raise ValueError(f"an 'rff' SVM needs n_components >= 1, got {self.n_components}")
        if self.kernel == "linear" and self.n_components != 0:
            raise ValueError("n_components is for kernel='rff' only")
        if self.gamma is not None and not self.gamma > 0:
            raise ValueError(f"gamma must be > 0 or None, got {self.gamma}")
        if self.steps < 1:
            raise ValueError(f"steps must be >= 1, got {self.steps}")
        if not 0.0 <= self.calibration_fraction < 1.0:
            raise ValueError(f"calibration_fraction must be in [0, 1), got {self.calibration_fraction}")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if isinstance(self.class_weight, tuple):
            d["class_weight"] = list(self.class_weight)
        return d


@_pytree
class SVMModel:
    """A trained SVM with its standardisation and probability calibration.

    Fields (F input features, D = F for 'linear', n_components for 'rff'):
      mean: (F,) float, training mean of each feature.
      scale: (F,) float, training standard deviation (1 for constant features).
      proj: (F, D) float, RFF frequencies W ((F, 0) for 'linear').
      phase: (D,) float, RFF phases b in [0, 2 pi) ((0,) for 'linear').
      w: (D,) float, weights on the (standardised, mapped) features.
      b: () float, intercept; the margin is f = w . phi(x) + b.
      platt_a, platt_b: () float, P(graspable) = sigmoid(platt_a f + platt_b).
      config: static SVMConfig the model was trained with.
    """

    mean: Array
    scale: Array
    proj: Array
    phase: Array
    w: Array
    b: Array
    platt_a: Array
    platt_b: Array
    config: SVMConfig = static(SVMConfig())

    @property
    def n_features(self) -> int:
        return int(self.mean.shape[0])


class SVM(NamedTuple):
    """An SVM recipe: its config and `fit(key, x, y, groups=None) -> SVMModel`."""

    config: SVMConfig
    fit: Callable[..., SVMModel]


# ---------------------------------------------------------------- training


def _map(kernel: str, z, proj, phase):
    if kernel == "linear":
        return z
    return jnp.sqrt(2.0 / proj.shape[1]) * jnp.cos(z @ proj + phase)


def _minimise(fun, params, steps: int):
    """`steps` L-BFGS iterations of `fun(params)` (inside jit). A backtracking line search
    compiles in about half the time of optax's default zoom search, to the same optimum."""
    opt = optax.lbfgs(linesearch=optax.scale_by_backtracking_linesearch(
        max_backtracking_steps=_BACKTRACK_STEPS, store_grad=True))
    value_and_grad = optax.value_and_grad_from_state(fun)

    def body(carry, _):
        p, state = carry
        value, grad = value_and_grad(p, state=state)
        updates, state = opt.update(grad, state, p, value=value, grad=grad, value_fn=fun)
        return (optax.apply_updates(p, updates), state), value

    (params, _), values = jax.lax.scan(body, (params, opt.init(params)), None, length=steps)
    return params, values


@functools.partial(jax.jit, static_argnames=("steps",))
def _fit_svm(phi, y_pm, c, n, C, squared, steps: int):
    """Rows with c = 0 are padding; n is the number of real rows; `squared` (traced bool)
    picks the squared hinge, so both losses share one compiled program."""

    def objective(p):
        w, b = p
        h = jnp.maximum(0.0, 1.0 - y_pm * (phi @ w + b))
        return 0.5 / (C * n) * jnp.dot(w, w) + jnp.sum(c * jnp.where(squared, h * h, h)) / n

    p0 = (jnp.zeros(phi.shape[1], phi.dtype), jnp.zeros((), phi.dtype))
    return _minimise(objective, p0, steps)


def _fit_platt(f: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Platt's sigmoid sigmoid(a f + b) by Newton's method with step halving, float64
    (Lin, Lin and Weng 2007: smoothed targets, a 2 x 2 system; no compilation needed)."""
    f = np.asarray(f, np.float64)
    n_pos = float(y.sum())
    n_neg = len(y) - n_pos
    t = np.where(y, (n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))

    def nll(a, b):
        z = a * f + b
        return float(np.mean(np.logaddexp(0.0, z) - t * z))

    a, b = 1.0, float(np.log((n_pos + 1.0) / (n_neg + 1.0)))
    for _ in range(_PLATT_STEPS):
        z = a * f + b
        p = 0.5 * (1.0 + np.tanh(0.5 * z))
        g = np.array([np.mean((p - t) * f), np.mean(p - t)])
        v = p * (1.0 - p)
        hess = np.array([[np.mean(v * f * f), np.mean(v * f)], [np.mean(v * f), np.mean(v)]])
        hess += 1e-12 * np.eye(2)
        step = np.linalg.solve(hess, g)
        cur, lam = nll(a, b), 1.0
        while lam > 1e-8 and nll(a - lam * step[0], b - lam * step[1]) > cur + 1e-4 * lam * g @ (-step):
            lam *= 0.5
        a, b = a - lam * step[0], b - lam * step[1]
        if np.abs(g).max() < 1e-9:
            break
    return a, b


def _check_xy(x, y, groups):
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] < 2 or x.shape[1] < 1:
        raise ValueError(f"x must be (n >= 2, F >= 1) features, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.all(np.isfinite(x), axis=1))
        raise ValueError(f"x has non-finite values in rows {bad[:10].tolist()}")
    y = np.asarray(y)
    if y.shape != (x.shape[0],):
        raise ValueError(f"y must be ({x.shape[0]},) labels, got shape {y.shape}")
    if not np.all((y == 0) | (y == 1)):
        raise ValueError("y must hold 0/1 (or bool) labels")
    y = y.astype(bool)
    if y.all() or not y.any():
        raise ValueError("y needs both classes")
    if groups is not None:
        groups = np.asarray(groups)
        if groups.shape != y.shape:
            raise ValueError(f"groups must be ({len(y)},), got shape {groups.shape}")
    return x.astype(np.float32), y, groups


def _calibration_split(key, y, groups, fraction):
    """Boolean mask of held-out calibration rows (both classes on both sides)."""
    n = len(y)
    if fraction == 0.0:
        return np.zeros(n, bool)
    # a numpy Generator seeded by the key: no XLA program per row count
    rng = np.random.default_rng(np.asarray(jax.random.key_data(key)).ravel().tolist())
    if groups is None:
        order = rng.permutation(n)
        cal = np.zeros(n, bool)
        cal[order[: max(1, round(fraction * n))]] = True
    else:
        uniq = np.unique(groups)
        order = uniq[rng.permutation(len(uniq))]
        sizes = np.array([np.sum(groups == g) for g in order])
        k = int(np.searchsorted(np.cumsum(sizes), fraction * n) + 1)
        cal = np.isin(groups, order[: min(k, len(uniq) - 1)])
    for name, part in (("calibration", cal), ("training", ~cal)):
        if not (y[part].any() and (~y[part]).any()):
            raise ValueError(f"the {name} split has only one class; use more data or groups, "
                             f"or calibration_fraction=0")
    return cal


def _bucket(n: int, smallest: int) -> int:
    return max(smallest, 1 << (n - 1).bit_length())


def _fit(config: SVMConfig, key, x, y, groups=None) -> SVMModel:
    x, y, groups = _check_xy(x, y, groups)
    key_cal, key_w, key_b = jax.random.split(key, 3)
    cal = _calibration_split(key_cal, y, groups, config.calibration_fraction)
    xt, yt = x[~cal], y[~cal]
    mean = xt.mean(0)
    std = xt.std(0)
    scale = np.where(std > _MIN_SCALE, std, 1.0).astype(np.float32)
    f = x.shape[1]
    if config.kernel == "rff":
        gamma = config.gamma if config.gamma is not None else 1.0 / f
        d = config.n_components
        proj = jnp.sqrt(2.0 * gamma) * jax.random.normal(key_w, (f, d), jnp.float32)
        phase = jax.random.uniform(key_b, (d,), jnp.float32, 0.0, 2 * np.pi)
    else:
        proj, phase = jnp.zeros((f, 0), jnp.float32), jnp.zeros((0,), jnp.float32)
    n_pos, n_neg = int(yt.sum()), int((~yt).sum())
    cw = config.class_weight
    if cw == "balanced":
        w_neg, w_pos = len(yt) / (2.0 * n_neg), len(yt) / (2.0 * n_pos)
    elif cw == "none":
        w_neg, w_pos = 1.0, 1.0
    else:
        w_neg, w_pos = cw
    # Rows padded to a power of two (weight 0) and mapped features to a power of two (zero
    # columns: their weights stay 0 under the L2 term): similar problems share one program.
    n = len(yt)
    rows = _bucket(n, _MIN_ROWS)
    z = np.zeros((rows, f), np.float32)
    z[:n] = (xt - mean) / scale
    y_pm = np.zeros(rows, np.float32)
    y_pm[:n] = np.where(yt, 1.0, -1.0)
    c = np.zeros(rows, np.float32)
    c[:n] = np.where(yt, w_pos, w_neg)
    phi = _map(config.kernel, jnp.asarray(z), proj, phase)
    dim = phi.shape[1]
    phi = jnp.pad(phi, ((0, 0), (0, _bucket(dim, _MIN_COLS) - dim)))
    (w, b), _ = _fit_svm(phi, jnp.asarray(y_pm), jnp.asarray(c), float(n), float(config.C),
                         config.loss == "squared_hinge", config.steps)
    w = w[:dim]
    model = SVMModel(mean=jnp.asarray(mean), scale=jnp.asarray(scale), proj=proj, phase=phase,
                     w=w, b=b, platt_a=jnp.ones(()), platt_b=jnp.zeros(()), config=config)
    held = cal if cal.any() else ~cal
    a, pb = _fit_platt(np.asarray(decision_function(model, x[held])), y[held])
    return dataclasses.replace(model, platt_a=jnp.asarray(a, jnp.float32),
                               platt_b=jnp.asarray(pb, jnp.float32))


def make_linear_svm(C: float = 1.0, *, loss: str = "squared_hinge",
                    class_weight: str | tuple[float, float] = "balanced", steps: int = 300,
                    calibration_fraction: float = 0.2) -> SVM:
    """A linear SVM trained with optax L-BFGS.

    Args:
      C: inverse regularisation strength (scikit-learn's C).
      loss: 'squared_hinge' (LinearSVC's default) or 'hinge'.
      class_weight: 'balanced', 'none' or (w_negative, w_positive).
      steps: L-BFGS iterations.
      calibration_fraction: share of rows (or groups) held out for Platt scaling.

    Returns:
      An `SVM` whose `fit(key, x, y, groups=None)` returns an `SVMModel`.

    Example:
      >>> svm = make_linear_svm(C=0.1)
      >>> model = svm.fit(jax.random.key(0), x_train, y_train)
      >>> p = predict_proba(model, x_test)
    """
    cfg = SVMConfig(kernel="linear", C=C, loss=loss, class_weight=class_weight, steps=steps,
                    calibration_fraction=calibration_fraction)
    return SVM(cfg, functools.partial(_fit, cfg))


def make_rff_svm(C: float = 1.0, *, n_components: int = 512, gamma: float | None = None,
                 loss: str = "squared_hinge", class_weight: str | tuple[float, float] = "balanced",
                 steps: int = 300, calibration_fraction: float = 0.2) -> SVM:
    """An RBF-kernel SVM approximated by random Fourier features, trained with optax L-BFGS.

    Args:
      C: inverse regularisation strength.
      n_components: D, random Fourier features (drawn from the key passed to `fit`).
      gamma: RBF width on standardised features; None = 1 / F.
      loss, class_weight, steps, calibration_fraction: as in `make_linear_svm`.

    Returns:
      An `SVM`; `fit(key, x, y, groups=None)` is reproducible from `key`.
    """
    cfg = SVMConfig(kernel="rff", C=C, loss=loss, class_weight=class_weight,
                    n_components=n_components, gamma=gamma, steps=steps,
                    calibration_fraction=calibration_fraction)
    return SVM(cfg, functools.partial(_fit, cfg))


# ---------------------------------------------------------------- prediction


@functools.partial(jax.jit, static_argnames=("kernel",))
def _decision(x, mean, scale, proj, phase, w, b, kernel: str):
    return _map(kernel, (x - mean) / scale, proj, phase) @ w + b


def _check_x(model: SVMModel, x):
    if x.ndim != 2 or x.shape[1] != model.n_features:
        raise ValueError(f"x must be (n, {model.n_features}) features, got shape {x.shape}")


def decision_function(model: SVMModel, x) -> jax.Array:
    """(n,) SVM margin f of the rows of `x` (n, F). Rows are padded to a power of two (at
    least 256) for the jitted kernel, so varying n compiles few programs."""
    x = jnp.asarray(x, model.mean.dtype)
    _check_x(model, x)
    n = x.shape[0]
    rows = _bucket(max(n, 1), _MIN_PREDICT_ROWS)
    if rows != n:
        x = jnp.pad(x, ((0, rows - n), (0, 0)))
    f = _decision(x, model.mean, model.scale, model.proj, model.phase, model.w, model.b,
                  model.config.kernel)
    return f[:n]


def predict_proba(model: SVMModel, x) -> jax.Array:
    """(n,) Platt-scaled probability of the positive class."""
    return jax.nn.sigmoid(model.platt_a * decision_function(model, x) + model.platt_b)


def predict(model: SVMModel, x) -> jax.Array:
    """(n,) bool, margin >= 0."""
    return decision_function(model, x) >= 0


# ---------------------------------------------------------------- files


_ARRAYS = ("mean", "scale", "proj", "phase", "w", "b", "platt_a", "platt_b")


def save_model(path, model: SVMModel, *, meta: Mapping | None = None) -> pathlib.Path:
    """Write `model` (and JSON-able `meta`) to the `.npz` file `path` (`mjxgrasp.npzfile`);
    returns the path."""
    from mjxgrasp import npzfile

    header = {"format": FORMAT, "version": VERSION, "config": model.config.to_dict(),
              "meta": dict(meta or {})}
    arrays = {k: np.asarray(getattr(model, k), np.float32) for k in _ARRAYS}
    return npzfile.write(path, arrays, header)


def load_model(path) -> tuple[SVMModel, dict]:
    """Read a file written by `save_model`: (model, meta).

    Raises:
      ValueError: naming the file, when it is missing, not an `.npz`, of another format or
        version, lacks an array, or holds arrays whose shapes do not fit together.
    """
    from mjxgrasp import npzfile

    path = pathlib.Path(path)
    files, header = npzfile.read(path, "an SVM model file")
    npzfile.check(path, header, FORMAT, VERSION, "an SVM model file")
    missing = [k for k in _ARRAYS if k not in files]
    if missing:
        raise InputError(f"{path}: missing arrays {', '.join(missing)}")
    try:
        config = SVMConfig(**header["config"])  # a class-weight list becomes a tuple there
    except (TypeError, ValueError, KeyError) as e:
        raise InputError(f"{path}: bad SVM config in header ({e})") from None
    a = {k: files[k] for k in _ARRAYS}
    f = a["mean"].shape[0] if a["mean"].ndim == 1 else -1
    d = f if config.kernel == "linear" else config.n_components
    want = {"mean": (f,), "scale": (f,), "proj": (f, 0 if config.kernel == "linear" else d),
            "phase": (0 if config.kernel == "linear" else d,), "w": (d,), "b": (),
            "platt_a": (), "platt_b": ()}
    bad = [f"{k} {a[k].shape} != {want[k]}" for k in _ARRAYS if a[k].shape != want[k]]
    if f < 1 or bad:
        raise InputError(f"{path}: array shapes do not fit a {config.kernel} SVM: {'; '.join(bad)}")
    if not all(np.all(np.isfinite(v)) for v in a.values()):
        raise InputError(f"{path}: non-finite model values")
    model = SVMModel(**{k: jnp.asarray(v) for k, v in a.items()}, config=config)
    return model, dict(header.get("meta", {}))


# ---------------------------------------------------------------- the grasp-point model


@dataclasses.dataclass(frozen=True)
class GraspPointModel:
    """The SVM together with the shape-context settings its features were made with.

    Fields:
      svm: the trained SVMModel (F = features.n_features).
      features: ShapeContextConfig of the patch features it expects.
      meta: free training summary (dataset, split, metrics), JSON-able.
    """

    svm: SVMModel
    features: scm.ShapeContextConfig
    meta: Mapping = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.svm.n_features != self.features.n_features:
            raise ValueError(f"SVM takes {self.svm.n_features} features, the shape-context "
                             f"config gives {self.features.n_features}")


def save_grasp_model(path, model: GraspPointModel) -> pathlib.Path:
    """Write a GraspPointModel as one `.npz` (the shape-context config goes in the header)."""
    meta = {**dict(model.meta), "shape_context": model.features.to_dict()}
    return save_model(path, model.svm, meta=meta)


def load_grasp_model(path) -> GraspPointModel:
    """Read a file of `save_grasp_model`; ValueError naming the file if it does not fit."""
    svm, meta = load_model(path)
    if "shape_context" not in meta:
        raise InputError(f"{path}: no shape_context settings in the header")
    try:
        features = scm.ShapeContextConfig.from_dict(meta.pop("shape_context"))
        return GraspPointModel(svm, features, meta)
    except (TypeError, ValueError) as e:
        raise InputError(f"{path}: incompatible grasp-point model ({e})") from None


@functools.lru_cache(maxsize=1)
def load_default_model() -> GraspPointModel:
    """The shipped model `mjxgrasp/ivc/data/grasp_svm.npz` (made by `dataset.train`)."""
    return load_grasp_model(DEFAULT_MODEL_PATH)


def patch_probability(model: GraspPointModel, patches: scm.PatchFeatures) -> jax.Array:
    """(Hp, Wp) P(graspable) of each patch that holds samples, 0 elsewhere.

    Only the patches with samples (a few hundred of 48 x 64) are classified, gathered into a
    buffer padded to a power of two (at least 256 rows)."""
    hp, wp, f = patches.features.shape
    idx = np.flatnonzero(np.asarray(patches.has_samples).ravel())
    take = np.zeros(_bucket(max(len(idx), 1), _MIN_PREDICT_ROWS), np.int64)
    take[: len(idx)] = idx
    x = jnp.asarray(patches.features).reshape(hp * wp, f)[take]
    p = predict_proba(model.svm, x)[: len(idx)]
    return jnp.zeros(hp * wp, p.dtype).at[idx].set(p).reshape(hp, wp)


def grasp_probability(model: GraspPointModel, contours, image_size, *, lengths=None,
                      closed=None) -> jax.Array:
    """Contours of one image -> (Hp, Wp) grasp-point probability map.

    Args:
      model: a GraspPointModel (e.g. `load_default_model()`).
      contours: polylines in px (list of (n_i, 2), or padded (C, L, 2) with `lengths`).
      image_size: (height, width) px.
      lengths: (C,) for padded contours.
      closed: (C,) bool, closed contours (their closing segment is added).

    Returns:
      (Hp, Wp) float in [0, 1]; patch (r, c) covers pixels x in [c p, c p + p),
      y in [r p, r p + p) with p = model.features.patch_px; 0 where no sample fell.
    """
    _, patches = scm.contour_features(contours, image_size, lengths=lengths, closed=closed,
                                      config=model.features)
    return patch_probability(model, patches)


def probability_at(prob_map, xy, patch_px: int = scm.DEFAULT_CONFIG.patch_px) -> np.ndarray:
    """P(p_j) of pixel positions: the value of the patch each point falls in.

    Args:
      prob_map: (Hp, Wp) from `grasp_probability`.
      xy: (M, 2) px positions (x right, y down), e.g. wireframe points projected into the
        left image.
      patch_px: patch side the map was made with.

    Returns:
      (M,) float64; 0 for points outside the map or with non-finite coordinates.
    """
    prob_map = np.asarray(prob_map)
    xy = np.asarray(xy, dtype=np.float64)
    if prob_map.ndim != 2:
        raise ValueError(f"prob_map must be (Hp, Wp), got shape {prob_map.shape}")
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy must be (M, 2), got shape {xy.shape}")
    ok = np.all(np.isfinite(xy), axis=1)
    cell = np.floor(np.where(ok[:, None], xy, -1.0) / patch_px).astype(np.int64)
    hp, wp = prob_map.shape
    ok &= (cell[:, 0] >= 0) & (cell[:, 0] < wp) & (cell[:, 1] >= 0) & (cell[:, 1] < hp)
    out = np.zeros(len(xy))
    out[ok] = prob_map[cell[ok, 1], cell[ok, 0]]
    return out


def local_maxima(prob_map, *, min_prob: float = 0.5, radius: int = 1,
                 patch_px: int = scm.DEFAULT_CONFIG.patch_px) -> tuple[np.ndarray, np.ndarray]:
    """Patches that are local maxima of the probability map (seeds of the plane search).

    A patch is a maximum when its value is >= `min_prob` and >= every patch within
    `radius` patches (a (2 radius + 1)^2 window); plateaus give every patch of the plateau.

    Returns:
      rc: (K, 2) int patch (row, col), sorted by decreasing probability.
      xy: (K, 2) float px, the patch centres.
    """
    import scipy.ndimage

    p = np.asarray(prob_map, dtype=np.float64)
    if p.ndim != 2:
        raise ValueError(f"prob_map must be (Hp, Wp), got shape {p.shape}")
    if radius < 1:
        raise ValueError(f"radius must be >= 1, got {radius}")
    peak = scipy.ndimage.maximum_filter(p, size=2 * radius + 1, mode="constant", cval=-np.inf)
    rc = np.argwhere((p >= peak) & (p >= min_prob))
    rc = rc[np.argsort(-p[rc[:, 0], rc[:, 1]], kind="stable")]
    return rc, (rc[:, ::-1] + 0.5) * patch_px
