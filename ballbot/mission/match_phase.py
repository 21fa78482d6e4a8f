"""The match as the robot reads it: live or dead, and the dead balls it knows of.

Pure bookkeeping over what perception hands it each frame (ball tracks and player tracks in the
court frame, and which court places the frame showed well); no images, no I/O.

- **Live play**: a tracked ball moving faster than ``live_ball_mps`` (and seen to cover
  ``MOVED_M``: a jumpy track is not play; nor is a known dead ball whose sightings shift as
  the car drives up to it), or a player moving faster
  than ``live_player_mps`` (running), is live play; the point is over once ``quiet_s`` has passed
  without either. Until then (and from the start, before anything has been seen for that long)
  the point is taken as live: the robot keeps off the court while it does not know.
- **A dead ball**: a confirmed track at rest (the tracker's stationary test over
  ``dead_after_s``) inside the fenced area, outside what is never fetched (the delivery zone),
  with no player within ``player_clear_m`` of it, once the point is over. A ball seen at rest
  while play is on is remembered too (the parked sweep goes on during the point), and fetched
  only once play is over; one that play moves on is forgotten as below. Balls are remembered
  where they were seen, after their tracks are gone (the cameras look elsewhere).
- **Forgetting**: a remembered ball that frames showing its place well have not seen for
  ``forget_s`` is gone (a player picked it up, or it was never there).
- **Candidates**: where a confirmed track was last seen before it left the view, not known
  dead (a ball still rolling as the cameras panned on): the parked sweep looks there again.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.perception.ball_tracker import Track, TrackerParams

Places = Callable[[np.ndarray], np.ndarray]  # (N, 2) court points -> (N,) bool
SAME_BALL_M = 0.4  # a stationary track this near a remembered ball is that ball
MOVED_M = 0.6  # a fast track is live play once its recent sightings span this much
CANDIDATE_M = 0.8  # a track's last place this near a known ball or another candidate is that
MAX_CANDIDATES = 5  # places remembered to look at again, the latest
NOISE_SIGMAS = 2.0  # a far ball at rest may spread this many sightings' sigmas (its ranging)


class MatchPhase(enum.Enum):
    """Whether a point is being played, as far as the robot can tell."""

    UNKNOWN = "unknown"  # not watched for long enough yet: treated as live
    LIVE = "live"
    DEAD = "dead"


@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseParams:
    """The match-phase rules' thresholds (the ball boy's task carries them)."""

    dead_after_s: float = 1.2
    live_ball_mps: float = 2.0
    live_player_mps: float = 1.6
    quiet_s: float = 2.0
    player_clear_m: float = 1.0
    forget_s: float = 1.5

    @staticmethod
    def of(task: BallBoyTask) -> PhaseParams:
        """The rules' thresholds a ball boy's task sets."""
        return PhaseParams(
            dead_after_s=task.dead_after_s,
            live_ball_mps=task.live_ball_mps,
            live_player_mps=task.live_player_mps,
            quiet_s=task.quiet_s,
            player_clear_m=task.player_clear_m,
        )

    def tracker(self) -> TrackerParams:
        """The ball tracker's parameters for this rule (its stationary window)."""
        return TrackerParams(stationary_after_s=self.dead_after_s, noise_sigmas=NOISE_SIGMAS)


@dataclass(slots=True)
class KnownBall:
    """A dead ball the robot knows of.

    Attributes:
        ball_id: its number (never reused).
        position_m: (2,) where it was last seen at rest (court frame).
        missed_s: how long frames that showed its place well have not seen it, since then.
        attempts: pickups tried on it.
    """

    ball_id: int
    position_m: np.ndarray
    missed_s: float = 0.0
    attempts: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Players:
    """Players as the obstacle tracker has them: (P, 2) centres and (P, 2) velocities."""

    centres_m: np.ndarray
    velocities_mps: np.ndarray

    @staticmethod
    def none() -> Players:
        """No players seen."""
        return Players(centres_m=np.zeros((0, 2)), velocities_mps=np.zeros((0, 2)))


class PlayerMotion:
    """Players' velocities from how far each obstacle track moved over the last ``window_s``.

    A tracker's filtered velocity flickers for a standing obstacle seen from a moving, panning
    car (a bench read at 1.7 m/s); the distance covered over a second and a half does not. What
    is wider than a player (``max_width_m``: a bench seen whole), or was seen whole and lower
    than one (the track's ``low``), is no player, and while the car moves no track is taken to
    move (seen from a few places in turn, through an estimate that moves too, a standing
    player's centre wanders by metres): then only a fast ball is play.
    """

    def __init__(self, window_s: float = 1.5, max_width_m: float = 1.2) -> None:
        self.window_s, self.max_width_m = window_s, max_width_m
        self._seen: dict[int, list[tuple[float, np.ndarray]]] = {}

    def update(
        self, t_s: float, tracks: list, car_m: np.ndarray | None = None, moving: bool = False
    ) -> Players:
        """The confirmed obstacle ``tracks`` seen at ``t_s``, the car at ``car_m``.

        Each track has ``track_id``, ``centre_m`` and ``width_m``.
        """
        centres, velocities, seen = [], [], {}
        for track in tracks:
            if track.width_m > self.max_width_m or getattr(track, "low", False):
                continue
            history = [h for h in self._seen.get(track.track_id, []) if t_s - h[0] <= self.window_s]
            history.append((t_s, track.centre_m))
            seen[track.track_id] = history
            span = history[-1][0] - history[0][0]
            velocity = np.zeros(2)
            if span >= 0.8 * self.window_s and not moving:
                velocity = (history[-1][1] - history[0][1]) / span
            centres.append(track.centre_m)
            velocities.append(velocity)
        self._seen = seen
        return Players(
            centres_m=np.array(centres).reshape(-1, 2),
            velocities_mps=np.array(velocities).reshape(-1, 2),
        )


class MatchModel:
    """Live or dead, and the dead balls (see the module docstring).

    Args:
        params: the thresholds.
        start_s: when watching began (the point counts as live for ``quiet_s`` after it).
        fetchable: which court points a dead ball may lie on to be fetched (inside the fence,
            off the net, outside the delivery zone).
        delivered: where the delivered balls lie (None: nowhere). Their tracks are never play:
            seen from the parking spot 12 m off, a delivered ball's sightings jump by its
            ranging, and it is neither known nor fetchable, so nothing else discounts them.
    """

    def __init__(
        self,
        params: PhaseParams,
        start_s: float,
        fetchable: Places,
        delivered: Places | None = None,
    ) -> None:
        self.params = params
        self.fetchable = fetchable
        self.delivered = delivered
        self.last_live_s = start_s
        self.seen_live = False
        self.cue = ""  # what last said play is live, in words
        self.known: list[KnownBall] = []
        self.given_up: list[np.ndarray] = []  # where balls lie that were given up on
        self.candidates: list[np.ndarray] = []  # where tracks were last seen, not known dead
        self._last_seen: dict[int, np.ndarray] = {}  # track id -> where it was last seen
        self._ids = itertools.count(1)
        self._last_s = start_s

    def phase(self, now_s: float) -> MatchPhase:
        """The phase at ``now_s``."""
        if now_s - self.last_live_s < self.params.quiet_s:
            return MatchPhase.LIVE if self.seen_live else MatchPhase.UNKNOWN
        return MatchPhase.DEAD

    def live(self, now_s: float) -> bool:
        """Whether the robot must keep off the court (live, or not yet known)."""
        return self.phase(now_s) is not MatchPhase.DEAD

    def update(
        self,
        t_s: float,
        tracks: list[Track],
        stationary: list[Track],
        players: Players,
        shown: Places | None,
    ) -> list[KnownBall]:
        """Take one frame's perception; returns the balls newly known dead.

        Args:
            t_s: the frame's time.
            tracks: the ball tracker's confirmed tracks seen lately.
            stationary: those of them at rest.
            players: the obstacle tracker's confirmed tracks.
            shown: which court places this frame showed well (None: it showed nothing: no
                pose to place them by).
        """
        dt, self._last_s = max(0.0, t_s - self._last_s), t_s
        p = self.params
        known = [b.position_m for b in self.known]  # a known ball "moving": its ranging, nearer
        fast = [
            t
            for t in tracks
            if self._moving(t)
            and not self._near(t.position_m, known, 1.5)
            and not (self.delivered is not None and bool(self.delivered(t.position_m[None])[0]))
        ]
        speeds = tm.hypot(players.velocities_mps[:, 0], players.velocities_mps[:, 1])
        running = np.flatnonzero(speeds > p.live_player_mps)
        if fast:
            xy, speed = fast[0].position_m.round(1).tolist(), fast[0].speed_mps
            self.cue = f"a ball at {xy} moving {speed:.1f} m/s"
        elif len(running):
            xy, speed = players.centres_m[running[0]].round(1).tolist(), speeds[running[0]]
            self.cue = f"a player at {xy} running {speed:.1f} m/s"
        if fast or len(running):
            self.last_live_s, self.seen_live = t_s, True
        new = self._note_dead(stationary, players)
        self._note_candidates(tracks)
        self._forget(dt, tracks, shown)
        return new

    def _note_candidates(self, tracks: list[Track]) -> None:
        """A track gone from view, not known dead: its last place is worth another look."""
        now = {t.track_id: t.position_m for t in tracks if hasattr(t, "track_id")}
        for track_id, xy in self._last_seen.items():
            if track_id in now or not bool(self.fetchable(xy[None])[0]):
                continue
            if self._near(xy, [b.position_m for b in self.known] + self.candidates, CANDIDATE_M):
                continue
            self.candidates = [*self.candidates, xy][-MAX_CANDIDATES:]
        self._last_seen = now
        known = [b.position_m for b in self.known]
        self.candidates = [c for c in self.candidates if not self._near(c, known, CANDIDATE_M)]

    @staticmethod
    def _near(xy: np.ndarray, places: list[np.ndarray], within_m: float) -> bool:
        return any(float(tm.hypot(*(xy - place))) < within_m for place in places)

    def _moving(self, track: Track) -> bool:
        """Fast now, and gone ``MOVED_M`` across its recent window (not one jumpy sighting).

        A far ball's sightings spread with its ranging noise: that much more, for a far one.
        """
        if track.speed_mps <= self.params.live_ball_mps or len(track.recent) < 2:
            return False
        points = np.array([xy for _, xy in track.recent])
        spread = float(tm.hypot(*(points.max(axis=0) - points.min(axis=0))))
        return spread >= MOVED_M + NOISE_SIGMAS * getattr(track, "noise_m", 0.0)

    def player_near(self, ball: KnownBall, players: Players) -> bool:
        """Whether a player stands within ``player_clear_m`` of ``ball``."""
        if len(players.centres_m) == 0:
            return False
        gaps = tm.hypot(*(players.centres_m - ball.position_m).T)
        return bool(np.min(gaps) < self.params.player_clear_m)

    def remove(self, ball: KnownBall) -> None:
        """Forget ``ball`` (taken)."""
        self.known = [b for b in self.known if b.ball_id != ball.ball_id]

    def forget_near(self, xy_m: np.ndarray, within_m: float) -> None:
        """Forget the known balls within ``within_m`` of ``xy_m``."""
        self.known = [b for b in self.known if float(tm.hypot(*(b.position_m - xy_m))) >= within_m]

    def give_up(self, ball: KnownBall) -> None:
        """Forget ``ball`` and never take a ball at rest where it lies for one again."""
        self.remove(ball)
        self.given_up.append(ball.position_m.copy())

    def move(self, ball: KnownBall, xy_m: np.ndarray) -> None:
        """``ball`` is seen at ``xy_m`` now (pushed): other known balls there are this one."""
        ball.position_m = np.asarray(xy_m, dtype=float).copy()
        self.known = [
            b
            for b in self.known
            if b is ball or float(tm.hypot(*(b.position_m - ball.position_m))) >= SAME_BALL_M
        ]

    def nearest(self, xy_m: np.ndarray, players: Players) -> KnownBall | None:
        """The known dead ball nearest ``xy_m`` that no player stands over (None: none)."""
        free = [b for b in self.known if not self.player_near(b, players)]
        if not free:
            return None
        return min(free, key=lambda b: float(tm.hypot(*(b.position_m - xy_m))))

    def _note_dead(self, stationary: list[Track], players: Players) -> list[KnownBall]:
        new = []
        for track in stationary:
            xy = track.position_m
            if not bool(self.fetchable(xy[None])[0]) or self._given_up_at(xy):
                continue
            same = [b for b in self.known if tm.hypot(*(b.position_m - xy)) < SAME_BALL_M]
            if same:
                same[0].position_m, same[0].missed_s = xy, 0.0
                continue
            ball = KnownBall(ball_id=next(self._ids), position_m=xy)
            if self.player_near(ball, players):
                continue
            self.known.append(ball)
            new.append(ball)
        return new

    def _given_up_at(self, xy: np.ndarray) -> bool:
        return any(float(tm.hypot(*(xy - place))) < SAME_BALL_M for place in self.given_up)

    def _forget(self, dt: float, tracks: list[Track], shown: Places | None) -> None:
        if shown is None or not self.known:
            return
        places = np.array([b.position_m for b in self.known])
        in_view = shown(places)
        seen = np.array([t.position_m for t in tracks]).reshape(-1, 2)
        for ball, showing in zip(list(self.known), in_view, strict=True):
            near = len(seen) and float(np.min(tm.hypot(*(seen - ball.position_m).T))) < SAME_BALL_M
            if near:
                ball.missed_s = 0.0
            elif showing:
                ball.missed_s += dt
                if ball.missed_s >= self.params.forget_s:
                    self.remove(ball)
