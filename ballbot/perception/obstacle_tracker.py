"""Obstacles followed from frame to frame on the court: where each is, how fast it walks.

Each obstacle seen (a blob's centre on the court, through the pose estimate) joins the nearest
track within ``match_m``, else starts one. A track is a filterpy constant-velocity Kalman filter
(a walking player turns and stops: white acceleration of 2 m/s^2), so a player crossing the
robot's path has a velocity to predict with. A new track counts only once seen in
``confirm_hits`` frames within ``confirm_s`` (one frame's speckle never enters the map). A track
is forgotten once it has gone unseen for ``lifetime_s`` of frames in which it should have been
seen (where it is in view: the caller says which places are), so a player who walks out of the
way stops blocking then; one that is merely out of view (the robot turned away from it) is kept
for ``memory_s``, or the robot would drive back into a player it has just driven round. One that
has stood (every sighting's centre within ``standing_m`` of its first, over ``standing_after_s``
or more: a bench, a player waiting) is kept out of view for ``standing_memory_s``: forgotten
after 5 s, a bench driven round was planned through again and again, each time the car turned
back and saw it (issue 17: 20 plans round it in 55 s beside the net post, sweep run 13).

Its width is the widest seen over the last ``width_window_s`` (legs open and close as a player
walks), and its centre is put behind the seen surface by its half-width (the blob's points lie
on the side facing the camera). A track is ``low`` once a sighting has shown it whole and lower
than a person (``Sighting.low``: a bench, its top at 0.9 m) and none has shown it taller: no
player stands there, and the cost map keeps a smaller margin round it.
"""

from __future__ import annotations

import collections
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import ballbot.transcendental as tm
from ballbot.perception.cv_kalman import KalmanFilter, cv_filter, cv_predict

# (N, 2) court places -> (N,) whether the frame shows each
InView = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, slots=True, kw_only=True)
class Sighting:
    """One obstacle seen in one frame, on the court.

    Attributes:
        centre_m: (2,) the centre of its seen surface, court frame.
        width_m: its width across the line of sight.
        camera_m: (2,) where the camera was (the line of sight runs from there).
        cut: the blob ran off the image's side: its centre and width are the part in view
            (a track it joins is kept alive by it, not moved; a new one may start from it).
        low: seen whole and lower than a person (True: a bench, a bag); seen taller (False);
            or the view's top cut it lower than that (None: cannot tell).
    """

    centre_m: np.ndarray
    width_m: float
    camera_m: np.ndarray
    cut: bool = False
    low: bool | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackerParams:
    """Tuning of the obstacle tracker.

    Attributes:
        match_m: a sighting this near a track's predicted centre is that track.
        confirm_hits: sightings that make a track count ...
        confirm_s: ... within this time of its first.
        lifetime_s: a track unseen this long while in view is forgotten ...
        memory_s: ... and one unseen this long wherever it is.
        accel_std_mps2: the filter's white acceleration.
        measurement_std_m: a sighting's centre's noise.
        min_width_m: no obstacle is taken narrower than this.
        width_window_s: the width is the widest seen over this long.
        max_speed_mps: no obstacle is taken to move faster (a sprinting player); the filter's
            velocity is held to it.
        stop_after_s: a track unseen this long is taken to have stopped (its velocity decays
            with this time constant): a player out of view is not walked on for seconds on a
            velocity the noise gave a standing one.
        standing_m: a track whose sightings all lie this near its first has stood ...
        standing_after_s: ... once seen over this long.
        standing_memory_s: how long a track that has stood is kept unseen out of view (in
            ``memory_s``'s place; unseen where it is in view, it goes after ``lifetime_s``).
    """

    match_m: float = 0.7
    confirm_hits: int = 2
    confirm_s: float = 0.5
    lifetime_s: float = 1.0
    memory_s: float = 5.0
    accel_std_mps2: float = 2.0
    measurement_std_m: float = 0.08
    min_width_m: float = 0.3
    width_window_s: float = 1.0
    max_speed_mps: float = 4.0
    stop_after_s: float = 0.3
    standing_m: float = 0.4
    standing_after_s: float = 2.0
    standing_memory_s: float = 30.0


@dataclass(slots=True)
class ObstacleTrack:
    """One obstacle as followed."""

    track_id: int
    kf: KalmanFilter
    born_s: float
    last_seen_s: float
    hits: int = 1
    confirmed: bool = False
    missed_s: float = 0.0  # unseen while in view, since last seen
    widths: collections.deque = field(default_factory=collections.deque)  # (t_s, width_m)
    first_m: np.ndarray | None = None  # its first sighting's centre
    wander_m: float = 0.0  # the farthest a sighting's centre has been from it
    seen_low: bool = False  # a sighting showed it whole and lower than a person ...
    seen_tall: bool = False  # ... and one showed it as tall as one

    @property
    def low(self) -> bool:
        """Seen whole and lower than a person, and never taller: no player (a bench)."""
        return self.seen_low and not self.seen_tall

    @property
    def centre_m(self) -> np.ndarray:
        """(2,) estimated centre."""
        return self.kf.x[:2, 0].copy()

    @property
    def velocity_mps(self) -> np.ndarray:
        """(2,) estimated velocity."""
        return self.kf.x[2:, 0].copy()

    @property
    def speed_mps(self) -> float:
        """Estimated speed."""
        return float(tm.hypot(*self.velocity_mps))

    @property
    def width_m(self) -> float:
        """The widest seen lately."""
        return max(w for _, w in self.widths)


class ObstacleTracker:
    """Tracks obstacles from per-frame sightings. Call ``update`` once per frame, in time order."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params or TrackerParams()
        self.tracks: list[ObstacleTrack] = []
        self._ids = itertools.count(1)
        self._last_s: float | None = None

    def confirmed(self) -> list[ObstacleTrack]:
        """The tracks that count."""
        return [t for t in self.tracks if t.confirmed]

    def update(self, t_s: float, sightings: list[Sighting], in_view: InView | None = None) -> None:
        """Predict every track to ``t_s``, match the sightings, start and forget tracks.

        ``in_view``: which places (N, 2) this frame shows (None: all); a track missed there
        counts towards its ``lifetime_s``.
        """
        p = self.params
        dt = 0.0 if self._last_s is None else max(0.0, t_s - self._last_s)
        self._last_s = t_s
        for track in self.tracks:
            if dt > 0.0:
                cv_predict(track.kf, dt, p.accel_std_mps2)
                self._bound_velocity(track, t_s, dt)
        centres = [self._centre(s) for s in sightings]
        free = set(range(len(sightings)))
        pairs = sorted(
            (float(tm.hypot(*(c - t.centre_m))), i, k)
            for i, c in enumerate(centres)
            for k, t in enumerate(self.tracks)
        )
        used: set[int] = set()
        for distance, i, k in pairs:
            if distance > p.match_m or i not in free or k in used:
                continue
            free.discard(i)
            used.add(k)
            self._hit(self.tracks[k], t_s, centres[i], sightings[i])
        missed = [t for k, t in enumerate(self.tracks) if k not in used]
        if missed:
            seen = np.ones(len(missed), bool)
            if in_view is not None:
                seen = np.asarray(in_view(np.array([t.centre_m for t in missed])), bool)
            for track, shown in zip(missed, seen, strict=True):
                track.missed_s += dt if shown else 0.0
        for i in sorted(free):
            track = self._new(t_s, centres[i], sightings[i].width_m)
            _note_height(track, sightings[i])
            self.tracks.append(track)
        self.forget(t_s)

    def forget(self, t_s: float) -> None:
        """Drop tracks missed in view for ``lifetime_s`` or unseen for ``memory_s``.

        And new ones that did not confirm within ``confirm_s``.
        """
        p = self.params
        self.tracks = [
            t
            for t in self.tracks
            if t.missed_s <= p.lifetime_s
            and t_s - t.last_seen_s <= (p.standing_memory_s if self.stood(t) else p.memory_s)
            and (t.confirmed or t_s - t.born_s <= p.confirm_s)
        ]

    def stood(self, track: ObstacleTrack) -> bool:
        """Whether ``track`` has stood: seen over ``standing_after_s``, within ``standing_m``."""
        p = self.params
        return track.last_seen_s - track.born_s >= p.standing_after_s and (
            track.wander_m <= p.standing_m
        )

    def _bound_velocity(self, track: ObstacleTrack, t_s: float, dt: float) -> None:
        """Hold the velocity to ``max_speed_mps``; let it decay while the track is unseen."""
        p = self.params
        velocity = track.kf.x[2:, 0]
        if t_s - track.last_seen_s > p.stop_after_s:
            velocity *= tm.exp(-dt / p.stop_after_s)
        speed = float(tm.hypot(*velocity))
        if speed > p.max_speed_mps:
            velocity *= p.max_speed_mps / speed

    def _centre(self, sighting: Sighting) -> np.ndarray:
        """The obstacle's centre: half its width behind its seen surface."""
        centre = np.asarray(sighting.centre_m, dtype=float)
        sight = centre - np.asarray(sighting.camera_m, dtype=float)
        distance = float(tm.hypot(*sight))
        if distance < 1e-6:
            return centre
        half = 0.5 * max(sighting.width_m, self.params.min_width_m)
        return centre + sight / distance * half

    def _hit(self, track: ObstacleTrack, t_s: float, centre: np.ndarray, seen: Sighting) -> None:
        track.last_seen_s, track.missed_s = t_s, 0.0
        track.hits += 1
        _note_height(track, seen)
        if t_s - track.born_s <= self.params.confirm_s and track.hits >= self.params.confirm_hits:
            track.confirmed = True
        if not seen.cut:
            track.kf.update(centre.reshape(2, 1))
            self._note_width(track, t_s, seen.width_m)
            assert track.first_m is not None
            track.wander_m = max(track.wander_m, float(tm.hypot(*(centre - track.first_m))))

    def _new(self, t_s: float, centre: np.ndarray, width_m: float) -> ObstacleTrack:
        p = self.params
        kf = cv_filter(centre, np.eye(2) * p.measurement_std_m**2, 1.5)  # a walk, any way
        track = ObstacleTrack(
            track_id=next(self._ids), kf=kf, born_s=t_s, last_seen_s=t_s, first_m=centre.copy()
        )
        track.confirmed = p.confirm_hits <= 1
        self._note_width(track, t_s, width_m)
        return track

    def _note_width(self, track: ObstacleTrack, t_s: float, width_m: float) -> None:
        track.widths.append((t_s, max(width_m, self.params.min_width_m)))
        while track.widths[0][0] < t_s - self.params.width_window_s:
            track.widths.popleft()


def _note_height(track: ObstacleTrack, seen: Sighting) -> None:
    """What a sighting showed of a track's height (``Sighting.low``)."""
    if seen.low is True:
        track.seen_low = True
    elif seen.low is False:
        track.seen_tall = True
