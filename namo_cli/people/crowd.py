"""Pedestrians as kinematic discs walking between waypoints: the social force model.

Each person ``a`` (a disc of radius ``r_a``, unit mass) walks to a waypoint along a route,
steered by the social force model in the form that `pysocialforce` uses by default (its
"extended social force model"), with the published parameters:

* desired force (Helbing & Molnar 1995, Phys. Rev. E 51, 4282): ``(v0_a e_a - v_a) / tau``,
  ``e_a`` pointing at the next corner of the route, ``v0_a`` ~ U(speed_min, speed_max),
  tau = 0.5 s; speed capped at 1.3 ``v0_a``;
* interaction with every other person ``b`` (Moussaid et al. 2009, Proc. R. Soc. B 276,
  2755): ``D = lambda (v_a - v_b) + e_ab`` (``e_ab`` the unit vector from a to b),
  ``t = D / |D|``, ``n`` its left normal, ``theta`` the signed angle from ``t`` to
  ``e_ab``, ``B = gamma |D|``, ``f = -A exp(-d/B) [exp(-(n' B theta)^2) t + sign(theta)
  exp(-(n B theta)^2) n]`` with A = 4.5 m/s^2, gamma = 0.35, lambda = 2, n = 2, n' = 3,
  ``d`` the centre distance; the angular term makes people side-step each other;
* body repulsion ``A_b exp(-g / B_b)`` along the outward normal, ``g`` the gap between
  the two discs, from every other person, from walls (normal = gradient of the static
  grid's distance transform) and from ``extra_discs`` (the robot, a carried box), which
  also get the interaction term above with their velocities: the form of Helbing,
  Farkas & Vicsek (2000, Nature 407, 487) with their B_b = 0.08 m but A_b = 10 m/s^2
  instead of their 2000 N / 80 kg = 25 m/s^2 (fitted to evacuations): with 25, two people
  walking towards each other in a 1.2 m corridor stopped face to face for good; with 10
  they pass in a 1.1 m one without their discs overlapping.

Why these and not Helbing & Molnar's 1995 potentials (pysocialforce's
``PedRepulsiveForce`` and ``SpaceRepulsiveForce``, tried first): their wall term
``U0/R exp(-d/R)`` of the centre distance (U0 = 10 m^2/s^2, R = 0.2 m) exceeds the driving
force ``v0/tau`` in any door narrower than about 1.2 m, and the point-particle elliptical
person term let two people crossing in a door circle each other, overlapping (centres
0.35-0.55 m apart), for tens of seconds. With the forces above they pass the scenes'
0.9-1.1 m doors.

Forces are evaluated for everyone before anyone moves (explicit Euler, sub-steps of at
most ``time_step_s``).

Non-penetration (beyond the model, whose forces are soft): a move that would bring a
person closer than ``r_a`` to a wall (bilinear distance transform), or overlap an extra
disc or another person, and closer than before, slides along that surface or, failing
that, is not made (people move one after the other, in index order). So people never
walk into walls, the robot, its box or each other, even when a queue presses from
behind; a robot-person contact can only come from the robot moving into a person.
``clamped_moves`` counts how often this fired.

Routes: 8-connected A* (:mod:`namo_cli.geometry.astar`) on a coarse copy of the grid
(``route_resolution_m``), on cells with ``r_a + route_margin_m`` clearance (``r_a`` when
that has no path), string-pulled into corners by line-of-sight tests on the fine distance
transform. A person aims at its current corner and advances to the next one when the
next is in sight with ``r_a + route_margin_m`` clearance, or, within ``corner_radius_m``
of the corner, in sight with ``r_a`` (less a cell) as the replanning test sees it (at 38a634d
and before, within the radius it advanced blind: at a wall's end it then pressed
against the wall towards a corner it could not see, re-planned, came back, and so on,
while a robot stood beside the corner); a waypoint is reached within
``arrival_radius_m``; then the person draws another waypoint of its component. A person
whose current corner stays out of sight for ``replan_after_s`` re-plans from where it is;
one whose remaining route has not shrunk by ``give_up_progress_m`` for ``give_up_after_s``
(a deadlock in a narrow corridor, a robot parked in the way) gives up and walks to another
waypoint, as people do; that trip is recorded with ``arrived=False``.

Delay (per person, and per completed :class:`Trip`): time walked minus the free-walking
time of the progress made, ``delay = T - P / v0_a``, where progress ``P`` is the decrease
of the remaining route length ``|x_a - c_k| + (length of the corners after c_k)``. The
route length is the shortest path in the static grid given to :meth:`Crowd.spawn`, so
``P`` is "the path actually needed" there (a re-planned route counts as needed, a detour
around a robot or a crowd does not). Free walking gives a small positive delay (starting
from rest, turning at corners); compare conditions with the same seeds.

Randomness: ``spawn`` draws one seed per person from ``rng``; each person's start, desired
speed and waypoint sequence come from its own generator, so two runs with the same seed
on grids that differ only locally (a box here or there) give the same people with the
same plans, which makes the delays paired samples.

Why not the `pysocialforce` package (MIT, numpy/numba/scipy/toml, installs here): its
obstacles are line segments sampled into points, with a Python loop per person over all
points (a grid's wall cells are 10^4 points); a person has one goal and stops at it (no
waypoint sequence, no routes through a building); the robot cannot be an external agent;
its ``PedState`` appends the whole state to a list at every step (memory grows with
time); the integration step is its ``step_width`` parameter, which is also the
potential's ``dt_step``; and importing it sets the root logger to DEBUG and opens a
``file.log`` in the working directory. Measured here:
3.6 ms per step for 20 people and 1200 obstacle points (line segments), 4.4 s of CPU per
simulated minute at 20 Hz: below the 20x real-time target before any grid walls or the
robot. So this module implements the published equations (numba kernels below).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from namo_cli.errors import ParamsError, SceneError
from namo_cli.geometry.astar import shortest_path
from namo_cli.geometry.grid import GridSpec
from namo_cli.geometry.inflate import distance_to_obstacles_m


@dataclass(frozen=True)
class CrowdConfig:
    """Pedestrians and the social force model (defaults: the published values).

    Attributes:
        count: Number of people.
        speed_min_mps: Lower bound of the desired speeds [m/s].
        speed_max_mps: Upper bound of the desired speeds [m/s].
        radius_m: Person disc radius [m].
        relaxation_time_s: tau of the desired force [s].
        max_speed_factor: Speed cap as a multiple of the desired speed [-].
        interaction_strength_mps2: A of the Moussaid interaction [m/s^2].
        interaction_gamma: gamma (range per unit of ``|D|``) [m].
        interaction_lambda: lambda, weight of the relative velocity in ``D`` [s].
        interaction_n: n, angular narrowness of the side-step term [-].
        interaction_n_prime: n', angular narrowness of the deceleration term [-].
        body_strength_mps2: A_b of the body repulsion (people, walls, discs) [m/s^2].
        body_range_m: B_b of the body repulsion [m].
        time_step_s: Integration step; ``step`` sub-divides longer intervals [s].
        arrival_radius_m: A waypoint is reached within this distance [m].
        corner_radius_m: A route corner is passed within this distance [m].
        route_margin_m: Routes keep this clearance beyond the radius where they can [m].
        route_resolution_m: Cell size of the routing grid [m].
        replan_after_s: Re-plan when the current corner is out of sight this long [s].
        give_up_after_s: Abandon a trip that made no progress for this long [s].
        give_up_progress_m: What counts as progress for ``give_up_after_s`` [m].
        spawn_gap_m: Minimum gap between people, and to ``avoid_discs``, at spawn [m].
    """

    count: int = 10
    speed_min_mps: float = 1.0
    speed_max_mps: float = 1.4
    radius_m: float = 0.25
    relaxation_time_s: float = 0.5
    max_speed_factor: float = 1.3
    interaction_strength_mps2: float = 4.5
    interaction_gamma: float = 0.35
    interaction_lambda: float = 2.0
    interaction_n: float = 2.0
    interaction_n_prime: float = 3.0
    body_strength_mps2: float = 10.0
    body_range_m: float = 0.08
    time_step_s: float = 0.05
    arrival_radius_m: float = 0.3
    corner_radius_m: float = 0.4
    route_margin_m: float = 0.1
    route_resolution_m: float = 0.1
    replan_after_s: float = 1.0
    give_up_after_s: float = 20.0
    give_up_progress_m: float = 0.3
    spawn_gap_m: float = 0.3

    def __post_init__(self) -> None:
        if self.count < 0:
            raise ParamsError("people.count must be >= 0")
        if not 0 < self.speed_min_mps <= self.speed_max_mps:
            raise ParamsError("people: need 0 < speed_min_mps <= speed_max_mps")
        positive = (
            "radius_m",
            "relaxation_time_s",
            "interaction_gamma",
            "body_range_m",
            "time_step_s",
            "arrival_radius_m",
            "route_resolution_m",
            "replan_after_s",
            "give_up_after_s",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ParamsError(f"people.{name} must be > 0")
        if self.max_speed_factor < 1.0:
            raise ParamsError("people.max_speed_factor must be >= 1")


@dataclass(frozen=True)
class Trip:
    """One finished walk from a waypoint (or from elsewhere, -1) to another.

    Attributes:
        person: Index of the person.
        from_waypoint: Waypoint index of the start; -1 for the spawn position or a
            trip started where the previous one was abandoned.
        to_waypoint: Waypoint index of the destination.
        start_s: Crowd time at the start [s].
        end_s: Crowd time at arrival [s].
        route_length_m: Length of the route planned at the start [m].
        progress_m: Route progress made (the path needed, see module docstring) [m].
        desired_speed_mps: The person's desired speed [m/s].
        arrived: False when the person gave up (``give_up_after_s``).
    """

    person: int
    from_waypoint: int
    to_waypoint: int
    start_s: float
    end_s: float
    route_length_m: float
    progress_m: float
    desired_speed_mps: float
    arrived: bool = True

    @property
    def delay_s(self) -> float:
        """Walking time minus the free-walking time of the progress [s]."""
        return (self.end_s - self.start_s) - self.progress_m / self.desired_speed_mps


def box_discs(
    center_xy_m: tuple[float, float], size_m: tuple[float, float], yaw_rad: float = 0.0
) -> np.ndarray:
    """Discs covering an oriented rectangle (a carried box), for ``extra_discs``.

    The long side is cut into ``ceil(long / short)`` pieces, each covered by the disc
    through its corners, so the union contains the rectangle.

    Returns:
        ``(K, 3)`` rows ``(x [m], y [m], radius [m])``.
    """
    long_m, short_m = max(size_m), min(size_m)
    n = max(1, math.ceil(long_m / max(short_m, 1e-9) - 1e-9))
    piece = long_m / n
    radius = 0.5 * math.hypot(piece, short_m)
    along = yaw_rad if size_m[0] >= size_m[1] else yaw_rad + math.pi / 2.0
    offsets = (np.arange(n) + 0.5) * piece - long_m / 2.0
    xs = center_xy_m[0] + offsets * math.cos(along)
    ys = center_xy_m[1] + offsets * math.sin(along)
    return np.stack([xs, ys, np.full(n, radius)], axis=1)


def surface_gaps(centres_m: np.ndarray, radii_m: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Gaps between discs and other discs: negative = overlap (a contact).

    Args:
        centres_m: ``(N, 2)`` centres [m] (people).
        radii_m: ``(N,)`` radii [m].
        discs: ``(M, 3)`` rows ``(x, y, radius)`` [m] (robot, box).

    Returns:
        ``(N, M)`` centre distance minus the sum of radii [m].
    """
    c = np.asarray(centres_m, dtype=float).reshape(-1, 2)
    d = np.asarray(discs, dtype=float).reshape(-1, 3)
    dist = np.hypot(c[:, None, 0] - d[None, :, 0], c[:, None, 1] - d[None, :, 1])
    return dist - np.asarray(radii_m, dtype=float).reshape(-1, 1) - d[None, :, 2]


# ---------------------------------------------------------------------- numba kernels


@numba.njit(cache=True)
def _bilinear(field, x, y, x0, y0, res):
    """Bilinear interpolation of a cell-centred field at world ``(x, y)``."""
    h, w = field.shape
    u = (x - x0) / res - 0.5
    v = (y - y0) / res - 0.5
    j0 = int(math.floor(u))
    i0 = int(math.floor(v))
    fu = u - j0
    fv = v - i0
    j1 = min(max(j0 + 1, 0), w - 1)
    i1 = min(max(i0 + 1, 0), h - 1)
    j0 = min(max(j0, 0), w - 1)
    i0 = min(max(i0, 0), h - 1)
    top = (1.0 - fu) * field[i1, j0] + fu * field[i1, j1]
    bottom = (1.0 - fu) * field[i0, j0] + fu * field[i0, j1]
    return (1.0 - fv) * bottom + fv * top


@numba.njit(cache=True)
def segment_clear(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    clear: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    thr: float,
) -> bool:
    """Whether every cell along the segment ``a -> b`` [m] has clearance >= ``thr`` [m].

    ``clear`` is an ``(H, W)`` distance transform [m] on a grid with origin ``(x0, y0)``
    and resolution ``res`` [m/px]; cells off the grid count as blocked.
    """
    h, w = clear.shape
    n = int(math.hypot(bx - ax, by - ay) / (0.7 * res)) + 1
    for k in range(n + 1):
        t = k / n
        j = int(math.floor((ax + t * (bx - ax) - x0) / res))
        i = int(math.floor((ay + t * (by - ay) - y0) / res))
        if i < 0 or j < 0 or i >= h or j >= w or clear[i, j] < thr:
            return False
    return True


@numba.njit(cache=True)
def _string_pull(pts, clear, x0, y0, res, thr):
    """Indices of the corners of a polyline after greedy line-of-sight shortcuts."""
    n = pts.shape[0]
    out = np.empty(n, dtype=np.int64)
    out[0] = 0
    m = 1
    anchor = 0
    for k in range(2, n):
        if not segment_clear(
            pts[anchor, 0], pts[anchor, 1], pts[k, 0], pts[k, 1], clear, x0, y0, res, thr
        ):
            anchor = k - 1
            out[m] = anchor
            m += 1
    if n > 1:
        out[m] = n - 1
        m += 1
    return out[:m]


@numba.njit(cache=True)
def _violation(px, py, nx, ny, r, clear, gx, gy, x0, y0, res, discs, pos, radii, a):
    """The outward normal of the first surface the move ``p -> n`` violates, or (0, 0).

    Surfaces: walls, the extra discs, and the other people (``pos``, ``radii``; person
    ``a`` itself is skipped).
    """
    c_new = _bilinear(clear, nx, ny, x0, y0, res)
    if c_new < r and c_new < _bilinear(clear, px, py, x0, y0, res):
        ux = _bilinear(gx, nx, ny, x0, y0, res)
        uy = _bilinear(gy, nx, ny, x0, y0, res)
        nrm = math.hypot(ux, uy)
        if nrm > 1e-12:
            return ux / nrm, uy / nrm, True
        return 0.0, 0.0, True
    for j in range(discs.shape[0]):
        dxn = nx - discs[j, 0]
        dyn = ny - discs[j, 1]
        dn = math.hypot(dxn, dyn)
        if dn < r + discs[j, 2] and dn < math.hypot(px - discs[j, 0], py - discs[j, 1]):
            if dn > 1e-12:
                return dxn / dn, dyn / dn, True
            return 0.0, 0.0, True
    for b in range(pos.shape[0]):
        if b == a:
            continue
        dxn = nx - pos[b, 0]
        dyn = ny - pos[b, 1]
        dn = math.hypot(dxn, dyn)
        if dn < r + radii[b] and dn < math.hypot(px - pos[b, 0], py - pos[b, 1]):
            if dn > 1e-12:
                return dxn / dn, dyn / dn, True
            return 0.0, 0.0, True
    return 0.0, 0.0, False


@numba.njit(cache=True)
def _interaction(px, py, vx, vy, r, qx, qy, ux, uy, rq, A, gamma, lam, n_ang, n_vel, A_b, B_b):
    """Force on a disc at ``p`` (velocity ``v``) from one at ``q`` (velocity ``u``).

    Moussaid et al. 2009's interaction plus the body repulsion (module docstring).
    """
    ex, ey = qx - px, qy - py
    d = math.hypot(ex, ey)
    if d < 1e-9:
        return 0.0, 0.0
    ex /= d
    ey /= d
    Dx = lam * (vx - ux) + ex
    Dy = lam * (vy - uy) + ey
    nD = math.hypot(Dx, Dy)
    fx, fy = 0.0, 0.0
    if nD > 1e-9:
        tx, ty = Dx / nD, Dy / nD
        theta = math.atan2(tx * ey - ty * ex, tx * ex + ty * ey)
        B = gamma * nD
        base = math.exp(-d / B)
        fv = -A * base * math.exp(-((n_vel * B * theta) ** 2))
        ft = 0.0
        if theta != 0.0:
            ft = -A * math.copysign(1.0, theta) * base * math.exp(-((n_ang * B * theta) ** 2))
        fx = fv * tx + ft * -ty
        fy = fv * ty + ft * tx
    mag = A_b * math.exp(-max(d - r - rq, 0.0) / B_b)
    return fx - mag * ex, fy - mag * ey


@numba.njit(cache=True)
def _crowd_substep(
    pos, vel, v0, radii, corners, suffix, ncorn, idx, remaining,
    delay, walked, progress, los_blocked, clamped, best_remaining, stalled,
    clear, gx, gy, x0, y0, res, discs, dt, prm,
):  # fmt: skip
    """One explicit-Euler step of the social force model, routes and delay bookkeeping.

    Returns ``(arrived, replan, give_up)`` flags per person; the caller acts on them.
    """
    tau, vmax_f = prm[0], prm[1]
    A, gamma, lam, n_ang, n_vel, A_b, B_b = prm[2], prm[3], prm[4], prm[5], prm[6], prm[7], prm[8]
    arrive_r, corner_r, route_margin, replan_s = prm[9], prm[10], prm[11], prm[12]
    give_up_s, give_up_m = prm[13], prm[14]
    n = pos.shape[0]
    force = np.zeros((n, 2))
    for a in range(n):
        k = idx[a]
        dx = corners[a, k, 0] - pos[a, 0]
        dy = corners[a, k, 1] - pos[a, 1]
        d = math.hypot(dx, dy)
        ex, ey = (dx / d, dy / d) if d > 1e-9 else (0.0, 0.0)
        fx = (v0[a] * ex - vel[a, 0]) / tau
        fy = (v0[a] * ey - vel[a, 1]) / tau
        pax, pay, vax, vay, ra = pos[a, 0], pos[a, 1], vel[a, 0], vel[a, 1], radii[a]
        for b in range(n):
            if b != a:
                ix, iy = _interaction(
                    pax, pay, vax, vay, ra, pos[b, 0], pos[b, 1], vel[b, 0], vel[b, 1],
                    radii[b], A, gamma, lam, n_ang, n_vel, A_b, B_b,
                )  # fmt: skip
                fx += ix
                fy += iy
        for j in range(discs.shape[0]):
            ix, iy = _interaction(
                pax, pay, vax, vay, ra, discs[j, 0], discs[j, 1], discs[j, 3], discs[j, 4],
                discs[j, 2], A, gamma, lam, n_ang, n_vel, A_b, B_b,
            )  # fmt: skip
            fx += ix
            fy += iy
        gap_wall = _bilinear(clear, pax, pay, x0, y0, res) - 0.5 * res - ra
        ux = _bilinear(gx, pax, pay, x0, y0, res)
        uy = _bilinear(gy, pax, pay, x0, y0, res)
        un = math.hypot(ux, uy)
        if un > 1e-12:
            mag = A_b * math.exp(-max(gap_wall, 0.0) / B_b)
            fx += mag * ux / un
            fy += mag * uy / un
        force[a, 0] = fx
        force[a, 1] = fy

    for a in range(n):
        vx = vel[a, 0] + force[a, 0] * dt
        vy = vel[a, 1] + force[a, 1] * dt
        sp = math.hypot(vx, vy)
        cap = vmax_f * v0[a]
        if sp > cap:
            vx *= cap / sp
            vy *= cap / sp
        px, py = pos[a, 0], pos[a, 1]
        nx, ny = px + vx * dt, py + vy * dt
        for attempt in range(2):
            ox, oy, bad = _violation(
                px, py, nx, ny, radii[a], clear, gx, gy, x0, y0, res, discs, pos, radii, a
            )
            if not bad:
                break
            if attempt == 0:
                clamped[a] += 1
            mx, my = nx - px, ny - py
            inward = mx * ox + my * oy
            if inward < 0.0:
                mx -= inward * ox
                my -= inward * oy
            nx, ny = px + mx, py + my
        else:
            _, _, bad = _violation(
                px, py, nx, ny, radii[a], clear, gx, gy, x0, y0, res, discs, pos, radii, a
            )
            if bad:
                nx, ny = px, py
        vel[a, 0] = (nx - px) / dt
        vel[a, 1] = (ny - py) / dt
        pos[a, 0] = nx
        pos[a, 1] = ny

    arrived = np.zeros(n, dtype=np.bool_)
    replan = np.zeros(n, dtype=np.bool_)
    give_up = np.zeros(n, dtype=np.bool_)
    for a in range(n):
        k = idx[a]
        last = ncorn[a] - 1
        px, py = pos[a, 0], pos[a, 1]
        while k < last:
            nx, ny = corners[a, k + 1, 0], corners[a, k + 1, 1]
            close = math.hypot(corners[a, k, 0] - px, corners[a, k, 1] - py) < corner_r
            # Near a corner, the next one counts once it is in sight (as the replanning
            # test sees it): past a wall's end, not through it.
            if (
                close and segment_clear(px, py, nx, ny, clear, x0, y0, res, radii[a] - res)
            ) or segment_clear(px, py, nx, ny, clear, x0, y0, res, radii[a] + route_margin):
                k += 1
            else:
                break
        idx[a] = k
        dist = math.hypot(corners[a, k, 0] - px, corners[a, k, 1] - py)
        r_new = dist + suffix[a, k]
        if k == last and dist < arrive_r:
            r_new = 0.0
            arrived[a] = True
        made = remaining[a] - r_new
        progress[a] += made
        delay[a] += dt - made / v0[a]
        walked[a] += dt
        remaining[a] = r_new
        if arrived[a] or segment_clear(
            px, py, corners[a, k, 0], corners[a, k, 1], clear, x0, y0, res, radii[a] - res
        ):
            los_blocked[a] = 0.0
        else:
            los_blocked[a] += dt
            if los_blocked[a] >= replan_s:
                replan[a] = True
                los_blocked[a] = 0.0
        if r_new < best_remaining[a] - give_up_m:
            best_remaining[a] = r_new
            stalled[a] = 0.0
        else:
            stalled[a] += dt
            if stalled[a] >= give_up_s and not arrived[a]:
                give_up[a] = True
    return arrived, replan, give_up


# ---------------------------------------------------------------------- the crowd


#: What :meth:`Crowd._build_map` sets (restored when a new map is refused).
_MAP_FIELDS = (
    "_clear", "_gx", "_gy", "_coarse_spec", "_route_tiers", "_labels", "_component",
    "_choices", "_routes",
)  # fmt: skip


class Crowd:
    """People walking between waypoints on a static grid (see the module docstring).

    Build one with :meth:`spawn`; advance it with :meth:`step`. State arrays are
    returned as copies.
    """

    def __init__(
        self,
        static: np.ndarray,
        spec: GridSpec,
        waypoints: np.ndarray,
        config: CrowdConfig,
        rng: np.random.Generator,
        avoid_discs: np.ndarray | None = None,
        starts: np.ndarray | None = None,
        first_goals: np.ndarray | None = None,
    ) -> None:
        """Same as :meth:`spawn`."""
        static = np.asarray(static, dtype=bool)
        if static.shape != tuple(spec.shape):
            raise ValueError(f"static grid {static.shape} does not match spec {spec.shape}")
        self.config = config
        self.spec = spec
        res = spec.resolution_m
        self._x0, self._y0, self._res = spec.origin_x_m, spec.origin_y_m, res
        self._wp = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        self._build_map(static)
        r = config.radius_m
        n = config.count
        seeds = rng.integers(0, 2**63 - 1, size=n)
        self._rngs = [np.random.default_rng(int(s)) for s in seeds]
        self._v0 = np.array(
            [g.uniform(config.speed_min_mps, config.speed_max_mps) for g in self._rngs]
        )
        self._radii = np.full(n, r)
        if starts is None:
            avoid = np.zeros((0, 3)) if avoid_discs is None else np.asarray(avoid_discs, float)
            self._pos = self._spawn_positions(avoid.reshape(-1, 3))
        else:
            self._pos = np.array(starts, dtype=float).reshape(n, 2)
            if any(self._clear_at(x, y) < r for x, y in self._pos):
                raise ValueError("a given start has no room for a person")
        self._vel = np.zeros((n, 2))
        kmax = 8
        self._corners = np.zeros((n, kmax, 2))
        self._suffix = np.zeros((n, kmax))
        self._ncorn = np.ones(n, dtype=np.int64)
        self._idx = np.zeros(n, dtype=np.int64)
        self._remaining = np.zeros(n)
        self._delay = np.zeros(n)
        self._walked = np.zeros(n)
        self._progress = np.zeros(n)
        self._los_blocked = np.zeros(n)
        self._best_remaining = np.zeros(n)
        self._stalled = np.zeros(n)
        self._clamped = np.zeros(n, dtype=np.int64)
        self._from = np.full(n, -1, dtype=np.int64)
        self._goal = np.zeros(n, dtype=np.int64)
        self._trip_start = np.zeros(n)
        self._trip_progress0 = np.zeros(n)
        self._trip_length = np.zeros(n)
        self._trips: list[Trip] = []
        self._time_s = 0.0
        self._prm = np.array(
            [
                config.relaxation_time_s,
                config.max_speed_factor,
                config.interaction_strength_mps2,
                config.interaction_gamma,
                config.interaction_lambda,
                config.interaction_n,
                config.interaction_n_prime,
                config.body_strength_mps2,
                config.body_range_m,
                config.arrival_radius_m,
                config.corner_radius_m,
                config.route_margin_m,
                config.replan_after_s,
                config.give_up_after_s,
                config.give_up_progress_m,
            ]
        )
        for a in range(n):
            self._start_trip(a, -1, to=None if first_goals is None else int(first_goals[a]))

    def _build_map(self, static: np.ndarray) -> None:
        """Clearance, its gradient, the routing grid and the usable waypoints of ``static``.

        Raises:
            SceneError: Fewer than two usable waypoints.
        """
        config, spec, res = self.config, self.spec, self._res
        clear = distance_to_obstacles_m(static, res)
        gy, gx = np.gradient(clear, res)
        self._clear = np.ascontiguousarray(clear, dtype=np.float64)
        self._gx = np.ascontiguousarray(gx, dtype=np.float64)
        self._gy = np.ascontiguousarray(gy, dtype=np.float64)
        r = config.radius_m

        # Routing grid: every f-th fine cell's clearance, two tiers (with and without margin).
        f = max(1, round(config.route_resolution_m / res))
        h, w = spec.shape
        rows = np.minimum(np.arange(math.ceil(h / f)) * f + f // 2, h - 1)
        cols = np.minimum(np.arange(math.ceil(w / f)) * f + f // 2, w - 1)
        coarse = clear[np.ix_(rows, cols)]
        self._coarse_spec = GridSpec(
            (len(rows), len(cols)), res * f, spec.origin_x_m, spec.origin_y_m
        )
        self._route_tiers = (
            (np.ascontiguousarray(coarse >= r + config.route_margin_m), r + config.route_margin_m),
            (np.ascontiguousarray(coarse >= r), r),
        )
        self._labels, _ = ndimage.label(self._route_tiers[1][0])

        # Waypoints: usable where a person fits; people use the component holding most.
        comp = np.zeros(len(self._wp), dtype=np.int64)
        for k, (x, y) in enumerate(self._wp):
            cell = self._nearest_cell(x, y, self._route_tiers[1][0])
            if cell is not None and self._clear_at(x, y) >= r:
                comp[k] = self._labels[cell]
        counts = np.bincount(comp, minlength=2)
        counts[0] = 0
        self._component = int(np.argmax(counts))
        if counts[self._component] < 2:
            raise SceneError("fewer than two reachable waypoints with room for a person")
        self._choices = np.flatnonzero(comp == self._component)
        self._routes: dict[tuple[int, int], np.ndarray | None] = {}

    def set_map(self, static: np.ndarray) -> None:
        """Walk on a changed map from now on (a box moved): routes are re-planned.

        Everyone keeps walking to the waypoint they were going to, re-routed from where
        they stand; one whose waypoint is no longer usable starts a new trip. When the new
        map leaves fewer than two usable waypoints, the old map stays.
        """
        static = np.asarray(static, dtype=bool)
        if static.shape != tuple(self.spec.shape):
            raise ValueError(f"static grid {static.shape} does not match {self.spec.shape}")
        saved = {k: getattr(self, k) for k in _MAP_FIELDS}
        try:
            self._build_map(static)
        except SceneError:
            for k, v in saved.items():
                setattr(self, k, v)
            return
        for a in range(self.count):
            goal = int(self._goal[a])
            corners = self._plan(self._pos[a], self._wp[goal]) if goal in self._choices else None
            if corners is None:
                self._start_trip(a, -1, exclude=goal)
            else:
                self._set_route(a, corners)

    @classmethod
    def spawn(
        cls,
        static: np.ndarray,
        spec: GridSpec,
        waypoints: np.ndarray,
        config: CrowdConfig,
        rng: np.random.Generator,
        avoid_discs: np.ndarray | None = None,
        starts: np.ndarray | None = None,
        first_goals: np.ndarray | None = None,
    ) -> Crowd:
        """Place ``config.count`` people at random and send each to a random waypoint.

        Args:
            static: ``(H, W) bool`` static occupancy, True = obstacle; routes and the
                delay's "path needed" are computed on it.
            spec: The grid.
            waypoints: ``(K, 2)`` destinations [m] (e.g. ``find_waypoints(...).xy``);
                those without room for a person, or outside the component that holds
                most of them, are never chosen (indices keep their meaning).
            config: Model parameters.
            rng: Source of the per-person seeds.
            avoid_discs: ``(M, 3)`` rows ``(x, y, radius)`` [m] kept clear at spawn
                (the robot's start).
            starts: ``(N, 2)`` start positions [m] instead of random ones (scripted
                encounters); the per-person generators are drawn all the same.
            first_goals: ``(N,)`` waypoint index of each person's first trip instead of
                a random one.

        Raises:
            SceneError: Fewer than two usable waypoints, or no room for the people.
        """
        return cls(static, spec, waypoints, config, rng, avoid_discs, starts, first_goals)

    # ------------------------------------------------------------------ state

    @property
    def count(self) -> int:
        """Number of people."""
        return self.config.count

    @property
    def time_s(self) -> float:
        """Simulated time since spawn [s]."""
        return self._time_s

    @property
    def positions(self) -> np.ndarray:
        """``(N, 2)`` centres [m]."""
        return self._pos.copy()

    @property
    def velocities(self) -> np.ndarray:
        """``(N, 2)`` velocities [m/s] over the last sub-step."""
        return self._vel.copy()

    @property
    def radii(self) -> np.ndarray:
        """``(N,)`` disc radii [m]."""
        return self._radii.copy()

    @property
    def desired_speeds(self) -> np.ndarray:
        """``(N,)`` desired speeds v0 [m/s]."""
        return self._v0.copy()

    @property
    def goals(self) -> np.ndarray:
        """``(N,) int`` waypoint index each person walks to."""
        return self._goal.copy()

    @property
    def waypoints_xy(self) -> np.ndarray:
        """``(K, 2)`` the waypoints [m] as given."""
        return self._wp.copy()

    @property
    def delay_s(self) -> np.ndarray:
        """``(N,)`` time walked minus free-walking time of the progress made [s]."""
        return self._delay.copy()

    @property
    def walked_s(self) -> np.ndarray:
        """``(N,)`` time walked [s] (all of the time since spawn)."""
        return self._walked.copy()

    @property
    def progress_m(self) -> np.ndarray:
        """``(N,)`` route progress made [m]."""
        return self._progress.copy()

    @property
    def clamped_moves(self) -> np.ndarray:
        """``(N,) int`` sub-steps in which the non-penetration constraint changed a move."""
        return self._clamped.copy()

    @property
    def trips(self) -> tuple[Trip, ...]:
        """Completed trips, in order of arrival."""
        return tuple(self._trips)

    def route(self, person: int) -> np.ndarray:
        """``(K, 2)`` the corners [m] still ahead of ``person`` (the last is its waypoint)."""
        return self._corners[person, self._idx[person] : self._ncorn[person]].copy()

    def route_length_m(self, from_waypoint: int, to_waypoint: int) -> float | None:
        """Length [m] of the route between two waypoints on this grid, or None."""
        corners = self._cached_route(from_waypoint, to_waypoint)
        if corners is None:
            return None
        pts = np.vstack([self._wp[from_waypoint], corners])
        return float(np.hypot(*np.diff(pts, axis=0).T).sum())

    # ------------------------------------------------------------------ stepping

    def step(
        self,
        dt_s: float,
        extra_discs: np.ndarray | None = None,
        extra_velocities: np.ndarray | None = None,
    ) -> None:
        """Advance by ``dt_s`` [s] in sub-steps of at most ``config.time_step_s``.

        Args:
            dt_s: Interval [s], >= 0.
            extra_discs: ``(M, 3)`` rows ``(x, y, radius)`` [m] that people avoid and
                never walk into: the robot, and a carried box (:func:`box_discs`). They
                are held fixed during the interval.
            extra_velocities: ``(M, 2)`` their velocities [m/s] (default 0), which the
                interaction term anticipates.
        """
        if dt_s < 0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        if dt_s == 0:
            return
        xyr = np.zeros((0, 3)) if extra_discs is None else np.asarray(extra_discs, float)
        xyr = xyr.reshape(-1, 3)
        vel = np.zeros((len(xyr), 2))
        if extra_velocities is not None:
            vel = np.asarray(extra_velocities, dtype=float).reshape(len(xyr), 2)
        discs = np.ascontiguousarray(np.hstack([xyr, vel]), dtype=np.float64)
        n_sub = max(1, math.ceil(dt_s / self.config.time_step_s - 1e-9))
        h = dt_s / n_sub
        for _ in range(n_sub):
            if self.count == 0:
                self._time_s += h
                continue
            arrived, replan, give_up = _crowd_substep(
                self._pos, self._vel, self._v0, self._radii, self._corners, self._suffix,
                self._ncorn, self._idx, self._remaining, self._delay, self._walked,
                self._progress, self._los_blocked, self._clamped, self._best_remaining,
                self._stalled,
                self._clear, self._gx, self._gy, self._x0, self._y0, self._res,
                discs, h, self._prm,
            )  # fmt: skip
            self._time_s += h
            for a in np.flatnonzero(arrived):
                self._finish_trip(int(a))
                self._start_trip(int(a), int(self._goal[a]))
            for a in np.flatnonzero(give_up & ~arrived):
                self._finish_trip(int(a), arrived=False)
                self._start_trip(int(a), -1, exclude=int(self._goal[a]))
            for a in np.flatnonzero(replan & ~arrived & ~give_up):
                corners = self._plan(self._pos[a], self._wp[self._goal[a]])
                if corners is not None:
                    self._set_route(int(a), corners)

    # ------------------------------------------------------------------ internals

    def _clear_at(self, x: float, y: float) -> float:
        return float(_bilinear(self._clear, x, y, self._x0, self._y0, self._res))

    def _nearest_cell(self, x: float, y: float, free: np.ndarray) -> tuple[int, int] | None:
        """The free routing cell nearest to ``(x, y)`` [m], or None when none is."""
        r0, c0 = self._coarse_spec.world_to_cell(x, y)
        h, w = free.shape
        for reach in (0, 1, 2, 4):
            rs = slice(max(r0 - reach, 0), min(r0 + reach + 1, h))
            cs = slice(max(c0 - reach, 0), min(c0 + reach + 1, w))
            cells = np.argwhere(free[rs, cs])
            if len(cells):
                cells += (rs.start, cs.start)
                k = int(np.argmin((cells[:, 0] - r0) ** 2 + (cells[:, 1] - c0) ** 2))
                return int(cells[k, 0]), int(cells[k, 1])
        cells = np.argwhere(free)
        if not len(cells):
            return None
        k = int(np.argmin((cells[:, 0] - r0) ** 2 + (cells[:, 1] - c0) ** 2))
        return int(cells[k, 0]), int(cells[k, 1])

    def _spawn_positions(self, avoid: np.ndarray) -> np.ndarray:
        """One position per person from its own generator (see module docstring)."""
        cfg = self.config
        r = cfg.radius_m
        h, w = self.spec.shape
        x1, y1 = self._x0 + w * self._res, self._y0 + h * self._res
        pos = np.zeros((cfg.count, 2))
        for a, g in enumerate(self._rngs):
            for _ in range(5000):
                x, y = g.uniform(self._x0, x1), g.uniform(self._y0, y1)
                if self._clear_at(x, y) < r + cfg.route_margin_m:
                    continue
                cell = self._coarse_spec.world_to_cell(x, y)
                if not self._coarse_spec.contains(*cell) or self._labels[cell] != self._component:
                    continue
                if a and np.min(np.hypot(*(pos[:a] - (x, y)).T)) < 2 * r + cfg.spawn_gap_m:
                    continue
                if len(avoid) and np.any(
                    np.hypot(avoid[:, 0] - x, avoid[:, 1] - y) < r + avoid[:, 2] + cfg.spawn_gap_m
                ):
                    continue
                pos[a] = (x, y)
                break
            else:
                raise SceneError(f"no room to place {cfg.count} pedestrians")
        return pos

    def _plan(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """Corners [m] of a route from ``start`` to ``goal`` (start excluded), or None."""
        for free, thr in self._route_tiers:
            s = self._nearest_cell(start[0], start[1], free)
            g = self._nearest_cell(goal[0], goal[1], free)
            if s is None or g is None:
                continue
            path = shortest_path(free, s, g, self._coarse_spec.resolution_m)
            if path is None:
                continue
            pts = self._coarse_spec.cells_to_world(path.cells)
            if len(pts) == 1:
                pts = np.vstack([pts, pts])
            pts[0], pts[-1] = start, goal
            keep = _string_pull(pts, self._clear, self._x0, self._y0, self._res, thr)
            return np.ascontiguousarray(pts[keep[1:]])
        return None

    def _cached_route(self, k: int, m: int) -> np.ndarray | None:
        if (k, m) not in self._routes:
            self._routes[(k, m)] = self._plan(self._wp[k], self._wp[m])
        return self._routes[(k, m)]

    def _set_route(self, a: int, corners: np.ndarray) -> None:
        k = len(corners)
        if k > self._corners.shape[1]:
            grow = max(k, 2 * self._corners.shape[1])
            self._corners = np.concatenate(
                [self._corners, np.zeros((self.count, grow - self._corners.shape[1], 2))], axis=1
            )
            self._suffix = np.concatenate(
                [self._suffix, np.zeros((self.count, grow - self._suffix.shape[1]))], axis=1
            )
        legs = np.hypot(*np.diff(corners, axis=0).T) if k > 1 else np.zeros(0)
        suffix = np.concatenate([np.cumsum(legs[::-1])[::-1], [0.0]])
        self._corners[a, :k] = corners
        self._corners[a, k:] = corners[-1]
        self._suffix[a, :k] = suffix
        self._suffix[a, k:] = 0.0
        self._ncorn[a] = k
        self._idx[a] = 0
        self._remaining[a] = float(np.hypot(*(corners[0] - self._pos[a]))) + suffix[0]
        self._los_blocked[a] = 0.0
        self._best_remaining[a] = self._remaining[a]
        self._stalled[a] = 0.0

    def _start_trip(self, a: int, from_wp: int, exclude: int = -1, to: int | None = None) -> None:
        """Send person ``a`` to ``to``, or a random waypoint but ``from_wp`` and ``exclude``."""
        if to is None:
            choices = self._choices[(self._choices != from_wp) & (self._choices != exclude)]
            if not len(choices):
                choices = self._choices[self._choices != from_wp]
            to = int(choices[self._rngs[a].integers(len(choices))])
        corners = self._cached_route(from_wp, to) if from_wp >= 0 else None
        p = self._pos[a]
        thr = self.config.radius_m - self._res
        if corners is not None and not segment_clear(
            p[0], p[1], corners[0, 0], corners[0, 1],
            self._clear, self._x0, self._y0, self._res, thr,
        ):  # fmt: skip
            corners = None
        if corners is None:
            corners = self._plan(p, self._wp[to])
        if corners is None:
            # Wedged off the routing grid: aim straight; the re-plan check retries.
            corners = self._wp[to][None, :].copy()
        self._set_route(a, corners)
        self._from[a] = from_wp
        self._goal[a] = to
        self._trip_start[a] = self._time_s
        self._trip_progress0[a] = self._progress[a]
        self._trip_length[a] = self._remaining[a]

    def _finish_trip(self, a: int, arrived: bool = True) -> None:
        self._trips.append(
            Trip(
                person=a,
                from_waypoint=int(self._from[a]),
                to_waypoint=int(self._goal[a]),
                start_s=float(self._trip_start[a]),
                end_s=self._time_s,
                route_length_m=float(self._trip_length[a]),
                progress_m=float(self._progress[a] - self._trip_progress0[a]),
                desired_speed_mps=float(self._v0[a]),
                arrived=arrived,
            )
        )
