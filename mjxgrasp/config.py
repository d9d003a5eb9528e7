"""Thresholds and constants of the geometric stages (relations, grouping, EGAs, hypotheses).

One frozen dataclass, `GeometryConfig`, holds every number; `default_config()` returns the
locked defaults. `parse_sets` and `replace` are the one override parser of the project: every
`--set NAME=VALUE` of every command, for this class and for `mjxgrasp.sim.protocol.SimConfig`,
goes through them (values typed from the field, validated by the class; unknown names and
values that do not parse are a `ValueError` naming them).

Choices where the paper is silent:
- Relation thresholds and group size: the paper gives none; its Table II is the only
  measurement of them, and the defaults are the values that reproduce its counts on this
  system's primitives of the four ERG scenes (`experiments/threshold_fit.py`,
  `results/erg/threshold_fit.csv`): cop_min 0.38 and coc_min 0.79 make co-planarity and
  co-colority keep the paper's share of pairs (pl / none, col / none; the median over the scenes
  of the per-scene fits 0.21-0.60 and 0.68-0.86); col_min 0.875 with groups of at least 6
  primitives bring the grouped pair counts closest to the paper's (55 vs 66 on the cup, 45 vs 10
  on the plate, 36 vs 45 cup/knife, 91 vs 434 three objects). cop 0.38 admits planes up to ~38
  deg apart: the paper's co-planarity was that permissive. Success against every threshold is
  in `results/erg/threshold_sweep.csv` (executed, not assumed).
- Grouping radius: 2D primitives are ~5 px apart (docs/readings.md sec. 1); 7.5 px reaches the next
  primitive along a contour but not the one after it.
- Openings: EGA1/EGA3 (pinch) start at 4 cm, EGA2/EGA4 start closed and open, EGA5 starts at
  the gripper's maximum opening of 10 cm.
- EGA4 shift `eps`: 1.5 cm, a fingertip's depth below the edge.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from mjxgrasp.errors import InputError, user_input


@dataclasses.dataclass(frozen=True)
class GeometryConfig:
    """Every threshold and constant of the geometry stages.

    Fields (units in brackets):
      cop_min: [1] co-planarity threshold, relation holds when cop >= cop_min.
      col_min: [1] collinearity threshold (grouping, radius rule).
      coc_min: [1] co-colority threshold.
      group_radius_px: [px] 2D distance for collinear neighbours when `neighbors` is absent.
      min_group_size: [primitives] large groups smaller than this are dropped.
      ega4_eps: [m] EGA4 goes in `eps` below the primitive, along minus the plane normal.
      delta_pinch: [m] initial opening of EGA1 and EGA3 (pinch, then close).
      delta_closed: [m] initial opening of EGA2 and EGA4 (start closed, then open).
      delta_open: [m] initial opening of EGA5 = the gripper's maximum opening.
      eps_sin: [1] sine below which a direction counts as lying along the joining line
        (3D co-planarity and EGA frames; 2D facing side for co-colority).
      eps_dist_m: [m] 3D distance below which two primitives coincide.
      eps_px: [px] 2D distance below which two 2D primitives coincide.
      unit_tol: [1] allowed | |direction| - 1 | in input validation.
      chunk_size: [rows] row block of the N x N relation computation (memory ~ chunk * N).
    """

    cop_min: float = 0.38
    col_min: float = 0.875
    coc_min: float = 0.79
    group_radius_px: float = 7.5
    min_group_size: int = 6
    ega4_eps: float = 0.015
    delta_pinch: float = 0.04
    delta_closed: float = 0.0
    delta_open: float = 0.10
    eps_sin: float = 1e-3
    eps_dist_m: float = 1e-6
    eps_px: float = 1e-3
    unit_tol: float = 1e-3
    chunk_size: int = 512

    def __post_init__(self):
        for name in ("cop_min", "col_min", "coc_min"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        for name in ("group_radius_px", "ega4_eps", "delta_pinch", "delta_closed",
                     "delta_open", "eps_sin", "eps_dist_m", "eps_px", "unit_tol"):
            v = getattr(self, name)
            if not v >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {v}")
        if self.min_group_size < 1:
            raise ValueError(f"min_group_size must be >= 1, got {self.min_group_size}")
        if self.chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {self.chunk_size}")

    def replace(self, **overrides: Any) -> "GeometryConfig":
        """A copy with some fields changed (see module-level `replace`)."""
        return replace(self, overrides)


def default_config() -> GeometryConfig:
    """The locked defaults."""
    return GeometryConfig()


def replace(cfg, overrides: Mapping[str, Any]):
    """`cfg` (any frozen config dataclass: `GeometryConfig`, `SimConfig`) with a flat
    `{name: value}` dict applied; string values (from the command line) are parsed to the type
    of the field's current value, and the result is validated by the class itself.

    Raises:
      InputError: unknown field (the message lists the valid ones), a value that does not
        parse, or a value the class refuses (the overrides are the user's).
    """
    fields = {f.name for f in dataclasses.fields(cfg)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise InputError(f"unknown setting(s) {unknown}; valid: {sorted(fields)}")
    parsed = {name: _parse(name, value, type(getattr(cfg, name)))
              for name, value in overrides.items()}
    with user_input():  # the class's own checks of the values given
        return dataclasses.replace(cfg, **parsed)


def _parse(name: str, value, typ):
    try:
        if typ is bool:
            if isinstance(value, str):
                low = value.strip().lower()
                if low not in ("1", "0", "true", "false", "yes", "no"):
                    raise ValueError
                return low in ("1", "true", "yes")
            return bool(value)
        if typ is int:
            f = float(value)
            if f != int(f):
                raise ValueError
            return int(f)
        if typ is float:
            f = float(value)
            if f != f:  # NaN
                raise ValueError
            return f
        return typ(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"setting {name} expects {typ.__name__}, got {value!r}") from None


def parse_sets(items: list[str] | None) -> dict[str, str]:
    """`["cop_min=0.9", "chunk_size=256"]` (repeated `--set NAME=VALUE`) -> dict.

    Raises:
      ValueError: an item without `=`, an empty name, or the same name twice.
    """
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--set expects NAME=VALUE, got {item!r}")
        if key in out:
            raise InputError(f"--set {key} given twice")
        out[key] = value.strip()
    return out
