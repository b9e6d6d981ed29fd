"""All parameters of the risk model in one frozen, validated dataclass.

The paper gives numbers only for epsilon (0.1 m) and the ellipse caps (a <= 50 m,
b <= 10 m) and the EF threshold (2.2). Every other default is a documented choice;
``docs/risk.md`` explains each one.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from erpf_sumo.checks import dotted, finite, non_negative, positive

_DISTANCES = ("footprint", "centre", "clearance")


@dataclass(frozen=True)
class RiskParams:
    """Parameters of the RPF, the history evolution factor and the risk ellipses.

    Construct with keyword arguments; every field is validated in ``__post_init__`` and a
    bad value raises ``ValueError`` naming the field.
    """

    d_safe: float = 5.0
    """[m] RPF influence radius: phi(d) = 0 for d >= d_safe. Also the scale of the
    evolution factor's sigmoid. Measured in the ``distance`` metric (see below)."""

    epsilon: float = 0.1
    """[m] The paper's epsilon: phi uses 1/max(d, epsilon), bounding phi by 1/epsilon."""

    alpha: float = 1.0
    """[m] RPF gain alpha_i (same for every obstacle); phi is in 1/m so alpha*phi is
    dimensionless. The MPC's gamma sets the absolute weight of the whole risk cost."""

    lam: float = 1.0
    """[-] lambda of the history evolution factor: eta in (1, 1 + lam)."""

    n_history: int = 10
    """[steps] N_H, the window of past distances averaged into dbar (one sample per
    control step; 10 steps = 1 s at a 0.1 s control period)."""

    forget_after: float = 1.0
    """[s] A neighbour unseen for longer than this is forgotten; if it reappears its
    history restarts as at first sight (dbar = current distance)."""

    distance: str = "footprint"
    """Distance metric d used by phi and eta (and so by both ``rpf`` and ``erpf``):
    ``"footprint"``: d = sqrt((s*dx)^2 + dy^2) with s = (W_ego + W_obs)/(L_ego + L_obs),
    which makes bumper contact and side contact the same d (see docs/risk.md);
    ``"centre"``: the paper's Euclidean centre distance (s = 1);
    ``"clearance"``: the gap between the two footprints (rounded rectangle),
    d = sqrt((s*gx)^2 + gy^2) with gx = max(|dx| - (L_ego + L_obs)/2, 0),
    gy = max(|dy| - (W_ego + W_obs)/2, 0) and s = d_safe/(d_safe + headway*v_f), v_f the
    speed of whichever of the two is behind: d_safe is reached at d_safe of side clearance
    and at d_safe + headway*v_f of bumper gap (docs/risk.md)."""

    headway: float = 0.0
    """[s] Time headway of the ``"clearance"`` metric: the field reaches d_safe + headway
    * v_f metres of bumper gap ahead of the follower of each pair (unused by the other
    metrics)."""

    # --- risk ellipse ----------------------------------------------------------------
    t_horizon: float = 3.0
    """[s] Planning horizon duration N*dt used in the kinematic reach of a."""

    a_max: float = 6.0
    """[m/s^2] Maximum feasible deceleration in the kinematic reach
    v_rel*t_horizon + a_max*t_horizon^2/2 of the semi-major axis."""

    a_cap: float = 50.0
    """[m] Cap on the semi-major axis a (paper: 50 m), applied before and after EF scaling."""

    b_cap: float = 10.0
    """[m] Cap on the semi-minor axis b (paper: 10 m), applied before and after EF scaling."""

    d_lat_max: float = 1.75
    """[m] Lateral motion budget d_lat,max in b (half a 3.5 m lane: an obstacle drifting
    this far has reached its lane edge)."""

    axis_min: float = 0.5
    """[m] Floor of both semi-axes, so a degenerate input (zero gap, zero width, equal
    speeds) still gives a proper ellipse and a finite ERF."""

    t_react: float = 0.5
    """[s] Reaction / manoeuvre-onset time: the part of the time window of hazard that
    exists even without closing speed."""

    twh_max: float = 3.0
    """[s] Cap on the time window of hazard (default: the planning horizon)."""

    ttc_cap: float = 100.0
    """[s] Value reported for TTC when there is no collision course (opening gap or zero
    relative speed); larger TTCs are clipped to it."""

    # --- adaptive evolution factor -----------------------------------------------------
    ttc_ref: float = 3.0
    """[s] TTC at which the TTC sigmoid is 1/2."""

    ttc_scale: float = 0.75
    """[s] Width of the TTC sigmoid."""

    twh_ref: float = 1.5
    """[s] TWH at which the TWH sigmoid is 1/2."""

    twh_scale: float = 0.5
    """[s] Width of the TWH sigmoid."""

    w_ttc: float = 0.6
    """[-] Weight of the TTC sigmoid in EF (the TWH sigmoid gets 1 - w_ttc)."""

    ef_min: float = 0.5
    """[-] Lower end of the EF range: a neighbour with no collision course shrinks its
    ellipse to half size, so the ego (on the base ellipse when a = gap) is outside it."""

    ef_gain: float = 2.5
    """[-] EF = ef_min + ef_gain * (w_ttc*s_T + (1-w_ttc)*s_W) lies in
    (ef_min, ef_min + ef_gain) = (0.5, 3)."""

    ef_threshold: float = 2.2
    """[-] The paper's EF threshold above which an obstacle counts as critical
    (a normalised score of 0.68 with the defaults)."""

    ef_brake: float = 0.0
    """[m/s^2] The paper's braking pulses: on every control step on which a neighbour ahead
    in the ego's path is critical, the applied acceleration is at most -ef_brake (as far as
    the step-change bound da_max allows from the previous input); the optimiser plans the
    rest of the horizon freely. 0 (default) turns it off. Controllers with the risk in the
    cost only."""

    ef_shift: float = 0.0
    """[m] ... and on those steps the lateral reference moves this far away from the
    nearest critical neighbour, at most to where the ego still fits in the target lane (the
    paper's in-lane shift that prepares a lane change). 0 (default) turns it off."""

    # --- ellipse cost -------------------------------------------------------------------
    alpha_r: float = 2.0
    """[-] Decay rate alpha of R = exp(-alpha (ERF - 1))."""

    w_ellipse: float = 1.0
    """[-] Weight of the ellipse term relative to the RPF term in the risk cost."""

    erf_smooth: float = 0.05
    """[-] delta of the smoothed ERF sqrt(ERF^2 + delta^2) used in the cost only, so the
    gradient stays defined at the obstacle centre."""

    def __post_init__(self) -> None:
        label = dotted("RiskParams")
        numbers = []
        for f in fields(self):
            val: Any = getattr(self, f.name)
            if f.name == "distance":
                if val not in _DISTANCES:
                    raise ValueError(
                        f"RiskParams.distance must be one of {_DISTANCES}, got {val!r}"
                    )
                continue
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise ValueError(f"RiskParams.{f.name} must be a number, got {val!r}")
            numbers.append(f.name)
        finite(self, *numbers, label=label)
        if int(self.n_history) != self.n_history or self.n_history < 1:
            raise ValueError(
                f"RiskParams.n_history must be an integer >= 1, got {self.n_history!r}"
            )
        positive(  # every remaining number must be > 0
            self, "d_safe", "epsilon", "alpha", "lam", "forget_after", "t_horizon", "a_max",
            "a_cap", "b_cap", "d_lat_max", "axis_min", "twh_max", "ttc_cap", "ef_min",
            "ttc_ref", "ttc_scale", "twh_scale", "ef_gain", "ef_threshold", "alpha_r",
            "erf_smooth", label=label,
        )
        non_negative(self, "t_react", "twh_ref", "w_ellipse", "headway", "ef_brake", "ef_shift",
                     label=label)
        if not 0.0 <= self.w_ttc <= 1.0:
            raise ValueError(f"RiskParams.w_ttc must be in [0, 1], got {self.w_ttc!r}")
        if self.epsilon >= self.d_safe:
            raise ValueError(
                f"RiskParams.epsilon ({self.epsilon}) must be smaller than d_safe ({self.d_safe})"
            )
        if not self.ef_min < self.ef_threshold < self.ef_min + self.ef_gain:
            raise ValueError(
                f"RiskParams.ef_threshold ({self.ef_threshold}) must lie inside the EF range "
                f"(ef_min, ef_min + ef_gain) = ({self.ef_min}, {self.ef_min + self.ef_gain})"
            )
        object.__setattr__(self, "n_history", int(self.n_history))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RiskParams:
        """Build from a mapping; unknown keys are an error (the message lists valid ones)."""
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - valid)
        if unknown:
            raise ValueError(
                f"unknown RiskParams field(s) {unknown}; valid fields: {sorted(valid)}"
            )
        return cls(**data)
