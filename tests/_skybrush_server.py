# ruff: noqa
# mypy: ignore-errors
"""Skybrush's own show code, as it is: the trajectory reader, the player and the binary encoder.

Quoted verbatim (whole definitions, nothing changed; only the definitions the
tests need, in the order the modules define them) from skybrush-io/skybrush-server,
commit 254ccc05e378d9dee7ccc3e77852b90c95615857 (2026-08-17), files

- ``src/flockwave/server/show/utils.py``: ``Point``, ``BoundingBoxCalculator``, and
  ``crc32_mavftp`` (on ``crcmod`` from PyPI, as upstream);
- ``src/flockwave/server/utils/generic.py``: ``constant`` (imported by player.py as
  ``from flockwave.server.utils import constant``);
- ``src/flockwave/server/show/trajectory.py``: ``TrajectorySegment``,
  ``TrajectorySpecification``;
- ``src/flockwave/server/show/player.py``: ``ZERO``, ``create_function_for_segment``
  and its two helpers, ``TrajectoryPlayer`` (player.py also imports
  ``pyledctrl.player.Player`` as ``LightPlayer``, for light programs; not needed for
  trajectories, and left out);
- ``src/flockwave/server/show/formats.py``: ``SkybrushBinaryShowFile`` with what it
  uses (``_read_exactly``, the block and feature types, the headers) and
  ``SegmentEncoder``.

The imports below are those of the quoted modules (the standard library and
``crcmod``). skybrush-server is licensed GPL-3.0-or-later (Copyright CollMot
Robotics Ltd.): this test helper, which quotes it, is under the same licence; it is
not part of the frpqp package and is not distributed with it. Excluded from ruff's
formatter (pyproject.toml), so it stays byte for byte as quoted.
"""

from bisect import bisect
from collections.abc import AsyncGenerator, Awaitable, Callable, Iterable, Sequence
from contextlib import aclosing
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from functools import partial
from io import SEEK_END, BytesIO
from itertools import chain
from math import ceil, floor, inf
from struct import Struct
from typing import IO, Any, ClassVar, cast

from crcmod import mkCrcFun as make_crc_function


# ------------------------------------------------------------ src/flockwave/server/show/utils.py

Point = tuple[float, float, float]
"""Type specification for a single point in a trajectory"""


class BoundingBoxCalculator:
    """Class that iteratively calculates the axis-aligned bounding box of a
    set of points.
    """

    _max: list[float] | None
    _min: list[float] | None

    def __init__(self, dim: int = 3):
        """Constructor.

        Parameters:
            dim: the dimensions of the bounding box
        """
        self._dim = int(dim)
        self._min, self._max = None, None

    @property
    def is_empty(self) -> bool:
        """Returns whether the bounding box is empty (has no points)."""
        return self._min is None

    def add(self, point: Sequence[float]) -> None:
        """Adds a new point to the set of points."""
        if self.is_empty:
            self._min = list(point)
            self._max = list(point)
        else:
            assert self._min is not None and self._max is not None
            for i in range(self._dim):
                self._min[i] = min(self._min[i], point[i])
                self._max[i] = max(self._max[i], point[i])

    def get_corners(self) -> tuple[Sequence[float], Sequence[float]]:
        """Returns the opposite corners of the bounding box.

        Raises:
            ValueError: if no points were added to the bounding box yet
        """
        if self.is_empty:
            raise ValueError("the bounding box is empty")
        else:
            assert self._min is not None and self._max is not None
            return tuple(self._min), tuple(self._max)

    def pad(self, amount: float) -> None:
        """Pads the bounding box on each side with the given padding.

        No changes are made when the bounding box has no points yet.
        """
        if amount < 0:
            raise ValueError("padding must be non-negative")

        if amount > 0 and not self.is_empty:
            assert self._min is not None and self._max is not None
            for i in range(self._dim):
                self._min[i] -= amount
                self._max[i] += amount


crc32_mavftp = make_crc_function(0x104C11DB7, initCrc=0, rev=True, xorOut=0)
"""CRC32 function used by ArduPilot's MAVFTP implementation and the Skybrush
binary file format.
"""


# ------------------------------------------------------------ src/flockwave/server/utils/generic.py

def constant(x: Any) -> Callable[..., Any]:
    """Function factory that returns a function that accepts an arbitrary
    number of arguments and always returns the same constant.

    Parameters:
        x (object): the constant to return

    Returns:
        callable: a function that always returns the given constant,
            irrespectively of its input
    """

    def func(*args, **kwds) -> Any:
        return x

    return func


# ------------------------------------------------------------ src/flockwave/server/show/trajectory.py

@dataclass(frozen=True)
class TrajectorySegment:
    """A single segment in a trajectory specification."""

    t: float
    """The start time of the segment, relative to the takeoff time of the
    trajectory.
    """

    duration: float
    """The total duration of the segment."""

    points: list[Point]
    """The control points of the segment, including the start and end point."""

    @property
    def has_control_points(self) -> bool:
        """Returns whether the keypoint has control points."""
        return len(self.points) > 2

    @property
    def start(self) -> Point:
        """Returns the start point of the segment."""
        return self.points[0]

    @property
    def end(self) -> Point:
        """Returns the end point of the segment."""
        return self.points[-1]

    @property
    def start_time(self) -> float:
        """Returns the start time of the segment, relative to the takeoff time."""
        return self.t

    @property
    def end_time(self) -> float:
        """Returns the end time of the segment, relative to the takeoff time."""
        return self.t + self.duration

    def split_at(
        self, fraction: float
    ) -> tuple["TrajectorySegment", "TrajectorySegment"]:
        """Splits the segment into two pieces at the given relative fraction.

        Parameters:
            fraction: the fraction to split the segment at

        Returns:
            the two smaller pieces that the segment was split into
        """
        if fraction < 0 or fraction > 1:
            raise ValueError("fraction must be between 0 and 1")
        elif fraction == 0:
            first = TrajectorySegment(self.t, 0, [self.start])
            second = self
        elif fraction == 1:
            first = self
            second = TrajectorySegment(self.end_time, 0, [self.end])
        else:
            first_points: list[Point] = []
            second_points: list[Point] = []
            first_points, second_points = self._split_helper(fraction, self.points)
            first_duration = self.duration * fraction
            first = TrajectorySegment(self.t, first_duration, first_points)
            second = TrajectorySegment(
                self.t + first_duration, self.duration - first_duration, second_points
            )

        return first, second

    def split_to_max_duration(
        self, max_duration: float
    ) -> Iterable["TrajectorySegment"]:
        """Splits the segment into smaller pieces such that the duration of
        each piece is less than or equal to the given maxium duration.
        """
        if max_duration <= 0:
            raise ValueError("maximum duration must be positive")

        num_splits = self.duration // max_duration
        current = self
        if num_splits:
            while num_splits > 0:
                ratio = 1 / (num_splits + 1)
                head, current = current.split_at(ratio)
                num_splits -= 1
                yield head
        yield current

    @staticmethod
    def _split_helper(
        t: float, points: Sequence[Point]
    ) -> tuple[list[Point], list[Point]]:
        """Helper function for splitting the segment at a given fraction.
        See https://pomax.github.io/bezierinfo/#splitting for more details.
        """
        left: list[Point] = []
        right: list[Point] = []

        while True:
            left.append(points[0])
            right.append(points[-1])
            n = len(points)
            if n > 1:
                new_points: list[Point] = []
                for i in range(n - 1):
                    new_points.append(
                        (
                            (1 - t) * points[i][0] + t * points[i + 1][0],
                            (1 - t) * points[i][1] + t * points[i + 1][1],
                            (1 - t) * points[i][2] + t * points[i + 1][2],
                        )
                    )
                points = new_points
            else:
                break

        right.reverse()
        return left, right


class TrajectorySpecification:
    """Class representing a Skybrush trajectory specification received from the
    client during a show upload.
    """

    def __init__(self, data: dict):
        """Constructor.

        Parameters:
            data: the raw JSON trajectory dictionary in the show specification
        """
        self._data = data

        version = self._data.get("version")
        if version is None:
            raise RuntimeError("trajectory must have a version number")
        if version != 1:
            raise RuntimeError("only version 1 trajectories are supported")

    @property
    def bounding_box(self) -> tuple[Point, Point]:
        """Returns the coordinates of the opposite corners of the axis-aligned
        bounding box of the trajectory.

        The first point will contain the minimum coordinates, the second will
        contain the maximum coordinates.

        Raises:
            ValueError: if the margin is negative or if the trajectory has no
                points
        """
        return self.get_padded_bounding_box()

    @property
    def duration(self) -> float:
        """Returns the total duration of the trajectory in seconds, _excluding_
        the time spent on the ground before takeoff. In other words, the returned
        duration is the time elapsed between the takeoff and the landing.
        """
        points = self._data.get("points")
        if points:
            t, _, _ = points[-1]
            return float(t)
        else:
            return 0.0

    @property
    def is_empty(self) -> bool:
        """Returns whether the trajectory is empty (i.e. has no points)."""
        return not bool(self._data.get("points"))

    @property
    def home_position(self) -> Point:
        """Returns the home position of the drone within the show. Units are
        in meters.
        """
        # TODO(ntamas): I think the 'home' is not here by default but one level
        # higher in the original JSON structure. I think it's time we created a
        # formal specification and stick to it. :-/
        home = self._data.get("home")
        if not home:
            points = self._data.get("points")
            if points:
                _, home, _ = points[0]

        if home and len(home) == 3:
            return float(home[0]), float(home[1]), float(home[2])
        else:
            return 0.0, 0.0, 0.0

    @property
    def landing_height(self) -> float:
        """Returns the height of the last point of the show, in meters.

        TODO(ntamas): this is correct only as long as the trajectory is
        pre-processed when we receive it and the last segment is cut. Fix this
        when we finally migrate to sending the entire trajectory from the client
        to the server.
        """
        height = self._data.get("landingHeight")
        if height is None:
            points = self._data.get("points")
            if points:
                _, last_pos, _ = points[-1]
                height = float(last_pos[2])
            else:
                height = 0.0
        return height

    @property
    def takeoff_time(self) -> float:
        """Returns the takeoff time of the drone within the show, in seconds."""
        return float(self._data.get("takeoffTime", 0.0))

    def get_padded_bounding_box(self, margin: float = 0) -> tuple[Point, Point]:
        """Returns the coordinates of the opposite corners of the axis-aligned
        bounding box of the trajectory, optionally padded with the given margin.

        The first point will contain the minimum coordinates, the second will
        contain the maximum coordinates.

        Parameters:
            margin: the margin to apply on each side of the bounding box

        Raises:
            ValueError: if the margin is negative or if the trajectory has no
                points
        """
        points = self._data.get("points", [])

        bbox = BoundingBoxCalculator(dim=3)
        for _, point, control_points in points:
            bbox.add(point)
            for control_point in control_points:
                bbox.add(control_point)

        if margin > 0:
            bbox.pad(margin)

        return bbox.get_corners()  # type: ignore

    def iter_segments(
        self, max_length: float = inf, absolute: bool = False
    ) -> Iterable[TrajectorySegment]:
        """Iterates over the segments of the trajectory.

        Args:
            max_length: maximum allowed length of a single segment, in seconds.
                Segments longer than this will be split as needed.
            absolute: whether to use absolute timestamps in the returned
                segments. When ``False``, the timestamp in each segment will be
                relative to the takeoff time of the trajectory. When ``True``,
                timestamps will be expressed relative to T=0 and an optional
                constant segment will be inserted in front of the first segment
                if the takeoff time is positive.
        """
        point_iter: Iterable[tuple[float, Point, list[Point]]] | None = self._data.get(
            "points"
        )
        if not point_iter:
            return

        prev_t: float | None = None
        start: Point | None = None

        if absolute:
            time_offset = self.takeoff_time
            if time_offset > 0:
                # We need to add a stationary segment
                point_iter = chain([(-time_offset, self.home_position, [])], point_iter)
        else:
            time_offset = 0.0

        for point in point_iter:
            t, point, control = point
            if prev_t is None:
                # This is the first keyframe so we simply make sure that there
                # are no control points
                if control:
                    raise ValueError("first keyframe must have no control points")
            else:
                # We have to be careful and round dt to three digits (i.e.
                # milliseconds, otherwise floating-point errors will slowly
                # accumulate. For instance, if every segment is 0.2 sec, we might
                # drift by ~160 msec over a minute or so)
                dt = round(t - prev_t, 3)
                if dt < 0:
                    raise ValueError(f"time should not move backwards at t = {t}")
                elif dt == 0:
                    raise ValueError(f"time should not stand still at t = {t}")
                else:
                    assert start is not None
                    points = [start, *control, point]
                    segment = TrajectorySegment(
                        t=prev_t + time_offset, duration=dt, points=points
                    )
                    if dt > max_length:
                        yield from segment.split_to_max_duration(max_length)
                    else:
                        yield segment

            prev_t, start = t, point

    def propose_scaling_factor(self) -> int:
        """Proposes a scaling factor to use in a Skybrush binary show file when
        storing the trajectory.
        """
        if self.is_empty:
            return 1

        mins, maxs = self.bounding_box

        coords = []
        coords.extend(abs(x) for x in mins)
        coords.extend(abs(x) for x in maxs)
        extremum = ceil(max(coords) * 1000)

        # With scale=1, we can fit values from 0 to 32767 into the binary show
        # file, so we basically need to divide (extremum+1) by 32768 and round
        # up. This gives us scale = 1 for extrema in [0; 32767],
        # scale = 2 for extrema in [32768; 65535] and so on.
        return ceil((extremum + 1) / 32768)


# ------------------------------------------------------------ src/flockwave/server/show/player.py

ZERO = (0.0, 0.0, 0.0)
"""All-zero point to return for empty trajectories"""


def create_function_for_segment(segment: TrajectorySegment) -> Callable[[float], Point]:
    """Creates a function for a trajectory segment that evaluates it at any
    given _ratio_ of the segment.

    Parameters:
        segment: the segment to evaluate

    Returns:
        a function that can be called with a ratio (between 0 and 1, inclusive)
        and returns the corresponding point on the segment
    """
    if segment.has_control_points:
        return _create_bezier_function_for_segment(segment)
    else:
        return _create_linear_interpolation_function(segment.start, segment.end)


def _create_bezier_function_for_segment(
    segment: TrajectorySegment,
) -> Callable[[float], Point]:
    coords = list(segment.points)

    def de_casteljau_step(start: int, length: int, ratio: float):
        if length <= 0:
            return coords[start]
        else:
            # Make sure to copy here so we don't alter coords
            p = [(1 - ratio) * x for x in de_casteljau_step(start, length - 1, ratio)]
            for i, x in enumerate(de_casteljau_step(start + 1, length - 1, ratio)):
                p[i] += ratio * x
            return p

    def func(ratio: float) -> Point:
        if ratio == 0:
            return tuple(coords[0])
        elif ratio == 1:
            return tuple(coords[-1])
        else:
            return tuple(de_casteljau_step(0, len(coords) - 1, ratio))

    return func


def _create_linear_interpolation_function(
    start: Point, end: Point
) -> Callable[[float], Point]:
    diff = [e - s for s, e in zip(start, end)]
    coeffs = list(zip(diff, start))

    def func(ratio: float) -> Point:
        return tuple(a * ratio + b for a, b in coeffs)  # ty:ignore[invalid-return-type]

    return func


class TrajectoryPlayer:
    """Trajectory player object that takes a trajectory and is able to tell
    where the drone should be at any given moment in time.
    """

    _current_segment: TrajectorySegment | None
    _current_segment_start_time: float
    _current_segment_end_time: float
    _current_segment_length: float

    _segments: list[TrajectorySegment]
    _start_times: list[float]
    _takeoff_time: float
    _trajectory: TrajectorySpecification

    def __init__(self, trajectory: TrajectorySpecification):
        """Constructor.

        Parameters:
            trajectory: the trajectory specification to play back
        """
        self._trajectory = trajectory

        self._takeoff_time = self._trajectory.takeoff_time

        # TODO: self._trajectory.takeoff_time taken into account later, hence we
        # now have absolute=False. We could probably refactor this to use
        # absolute=True and simplify the logic.
        self._segments = list(self._trajectory.iter_segments(absolute=False))
        self._num_segments = len(self._segments)
        self._start_times = [
            segment.start_time + self._takeoff_time for segment in self._segments
        ]
        if self._segments:
            self._start_times.append(self._segments[-1].end_time + self._takeoff_time)

        self._reset()

    def _reset(self) -> None:
        """Resets the state of the trajectory player."""
        self._select_segment(-1)

    @property
    def ended(self) -> bool:
        """Returns whether the trajectory has ended, i.e. we have seeked to a
        position that is after the end of the last segment.
        """
        return self._segment_index >= self._num_segments

    def is_before_takeoff(self, time: float) -> bool:
        """Returns whether the given timestamp is before the takeoff time of
        the mission.
        """
        return time < self._takeoff_time

    def position_at(self, time: float) -> Point:
        """Returns the position where the drone should be at the given timestamp
        when flying the trajectory.

        Parameters:
            time: the timestamp
        """
        self._seek_to(time)

        if self._current_segment_length > 0:
            ratio = (
                time - self._current_segment_start_time
            ) / self._current_segment_length
        else:
            # This branch is used for time instants after the last segment
            ratio = 0

        return self._current_segment_func(ratio)

    def _seek_to(self, time: float) -> None:
        """Updates the state variables of the current trajectory if needed to
        ensure that its current segment includes the given time.
        """
        if time >= self._current_segment_start_time:
            if time <= self._current_segment_end_time:
                # We are done.
                return
            if self._segment_index < self._num_segments - 1:
                # Maybe we only need to step to the next segment? This is the
                # common case
                next_end = self._start_times[self._segment_index + 2]
                if next_end >= time:
                    # We are done.
                    self._select_segment(self._segment_index + 1)
                    return
            else:
                # Reached the end of the trajectory
                self._select_segment(self._num_segments)
                return

        # Do things the hard way, with binary search.
        index = bisect(self._start_times, time)
        self._select_segment(index - 1)

    def _select_segment(self, index: int) -> None:
        """Updates the state variables of the current trajectory if needed to
        ensure that the segmet with the given index is the one that is currently
        selected.
        """
        self._segment_index = index

        if index < 0:
            self._current_segment = None
            self._current_segment_start_time = -inf
            self._current_segment_length = 0
            if self._num_segments > 0:
                self._current_segment_end_time = self._start_times[0]
                self._current_segment_func = constant(tuple(self._segments[0].start))
            else:
                self._current_segment_end_time = inf
                self._current_segment_func = constant(ZERO)

        elif index >= self._num_segments:
            self._current_segment = None
            self._current_segment_length = 0
            self._current_segment_end_time = inf
            if self._num_segments > 0:
                self._current_segment_start_time = self._start_times[-1]
                self._current_segment_func = constant(tuple(self._segments[-1].end))
            else:
                self._current_segment_start_time = -inf
                self._current_segment_func = constant(ZERO)

        else:
            self._current_segment = self._segments[index]
            self._current_segment_start_time = self._start_times[index]
            self._current_segment_end_time = self._start_times[index + 1]
            self._current_segment_length = (
                self._current_segment_end_time - self._current_segment_start_time
            )
            self._current_segment_func = create_function_for_segment(
                self._current_segment
            )


# formats.py: from .utils import crc32_mavftp as crc32
crc32 = crc32_mavftp

# ------------------------------------------------------------ src/flockwave/server/show/formats.py

_SKYBRUSH_BINARY_FILE_MARKER: bytes = b"skyb"


_SKYBRUSH_BINARY_FILE_HEADER: list[bytes] = [
    # Version 0 -- never existed
    b"",
    # Version 1 header
    b"skyb\x01",
    # Version 2 header with CRC feature bit
    b"skyb\x02\x01\x00\x00\x00\x00",
]


async def _read_exactly(
    fp: IO[bytes],
    length: int,
    offset: int | None = None,
    *,
    message: str = "unexpected end of block in Skybrush file",
):
    if offset is not None:
        fp.seek(offset)
    data = fp.read(length)
    if len(data) != length:
        raise IOError(message)
    return data


class SkybrushBinaryFormatBlockType(IntEnum):
    """Enum representing the possible block types in a Skybrush binary file."""

    TRAJECTORY = 1
    LIGHT_PROGRAM = 2
    COMMENT = 3
    RTH_PLAN = 4
    YAW_CONTROL = 5
    EVENT_LIST = 6


class SkybrushBinaryFileBlock:
    """Class representing a single block in a Skybrush binary file."""

    _contents: bytes | None
    """The contents of the block, or `None` if the block was constructed with an async
    loader and the loader has not been invoked yet.
    """

    _loader: Callable[[], Awaitable[bytes]] | None
    """An optional async function that can be invoked to load the contents of the block
    from the backing file-like object. This is used to support lazy loading of block
    contents.
    """

    def __init__(
        self,
        type: int,
        contents: bytes | None | Callable[[], Awaitable[bytes]],
    ):
        """Constructor.

        Parameters:
            type: type of the block
            contents: the contents of the block, or an async function that resolves
                to the contents of the block when invoked with no arguments
        """
        self.type = type

        if callable(contents):
            self._loader = cast(Callable[[], Awaitable[bytes]], contents)
            self._contents = None
        else:
            self._loader = None
            self._contents = contents

    @property
    def consumed(self) -> bool:
        """Whether the block has already been consumed, i.e. loaded from the
        backing awaitable.

        Returns True if the block was constructed without an awaitable.
        """
        return self._loader is None

    async def read(self) -> bytes:
        """Reads the raw body of this block."""
        if self._contents is None and self._loader is not None:
            self._contents = await self._loader()
            self._loader = None

        assert self._contents is not None
        return self._contents


class SkybrushBinaryFileFeatures(IntFlag):
    """Feature flags used in the header of Skybrush binary show files from
    version 2 onwards.
    """

    NONE = 0
    CRC32 = 1


class SkybrushBinaryShowFile:
    """Class representing a Skybrush binary show file, backed by a
    file-like object.
    """

    _checksum_validated: bool = False
    """Whether the checksum of the file has already been validated."""

    _features: SkybrushBinaryFileFeatures = SkybrushBinaryFileFeatures.NONE
    """The optional features (checksum etc) added to this binary show file."""

    _start_of_crc_bytes: int | None = None
    """Byte index of the CRC bytes in the show file, `None` if not known yet
    or if the show has no CRC bytes.
    """

    _start_of_first_block: int | None = None
    """Byte index of the first block in the show file, `None` if not known yet."""

    _header_struct: ClassVar[Struct] = Struct("<BH")

    _fp: IO[bytes]

    @classmethod
    def create_in_memory(cls, version: int = 2):
        return cls.from_bytes(data=None, version=version)

    @classmethod
    def from_bytes(cls, data: bytes | None = None, *, version: int = 2):
        """Creates an in-memory Skybrush binary show file.

        Parameters:
            data: the show file data; `None` means to create a new show file
                with a header but no blocks yet
            version: the version number of the binary show file when it is
                created anew; ignored when `data` is not `None`
        """
        if not data:
            if version >= 1 and version < len(_SKYBRUSH_BINARY_FILE_HEADER):
                data = _SKYBRUSH_BINARY_FILE_HEADER[version]
            else:
                raise RuntimeError(f"Unsupported version number: {version}")
        return cls(BytesIO(data))

    def __init__(self, fp: IO[bytes]):
        """Constructor.

        Parameters:
            fp: the file-like object that stores the show data
        """
        if isinstance(fp, BytesIO):
            self._buffer = fp

        # we go with sync file IO because Trio's async file IO has a significant
        # overhead due to thread switching and we are unlikely to block the main
        # loop as we mostly work directly in memory

        self._checksum_validated = False
        self._fp = fp
        self._features = SkybrushBinaryFileFeatures.NONE
        self._version = None
        self._start_of_first_block = None

    async def __aenter__(self):
        self._fp.__enter__()
        # await self._fp.__aenter__()
        return self

    async def __aexit__(self, exc_type, exc_value, tb):
        return self._fp.__exit__(exc_type, exc_value, tb)
        # return await self._fp.__aexit__(exc_type, exc_value, tb)

    async def _rewind(self) -> None:
        """Rewinds the internal read/write pointer of the underlying file-like
        object to the start of the first block in the file.
        """
        if self._start_of_first_block is None:
            self._fp.seek(0)
            # await self._fp.seek(0)

            self._version = await self._expect_header()
            if self._version == 1:
                self._features = SkybrushBinaryFileFeatures.NONE
            elif self._version == 2:
                feature_flags = self._fp.read(1)
                # feature_flags = await self._fp.read(1)
                self._features = SkybrushBinaryFileFeatures(feature_flags[0])
            else:
                raise RuntimeError("only version 1 files are supported")

            if self._features & SkybrushBinaryFileFeatures.CRC32:
                self._start_of_crc_bytes = self._fp.tell()
                self._fp.read(4)
                # self._start_of_crc_bytes = await self._fp.tell()
                # await self._fp.read(4)
            else:
                self._start_of_crc_bytes = None

            self._start_of_first_block = self._fp.tell()
            # self._start_of_first_block = await self._fp.tell()
        else:
            self._fp.seek(self._start_of_first_block)
            # await self._fp.seek(self._start_of_first_block)

    async def _expect_header(self) -> int:
        """Reads the beginning of the buffer to check whether the Skybrush binary
        file header is to be found there. Throws a RuntimeError if the file
        header is invalid.

        Returns:
            the Skybrush binary file schema version
        """
        header = self._fp.read(4)
        # header = await self._fp.read(4)
        if header != _SKYBRUSH_BINARY_FILE_MARKER:
            raise RuntimeError(f"expected Skybrush binary file header, got {header!r}")

        # version = await self._fp.read(1)
        version = self._fp.read(1)
        return ord(version)

    async def add_block(self, type: SkybrushBinaryFormatBlockType, body: bytes) -> None:
        """Adds a new block to the end of the Skybrush file."""
        seekable = self._fp.seekable()

        if seekable:
            self._fp.seek(0, SEEK_END)
            # await self._fp.seek(0, SEEK_END)

        if len(body) >= 65536:
            raise ValueError(
                f"body too large; maximum allowed length is 65535 bytes, got {len(body)}"
            )

        header = self._header_struct.pack(type, len(body))
        self._fp.write(header)
        self._fp.write(body)
        # await self._fp.write(header)
        # await self._fp.write(body)

    async def add_comment(self, comment: str | bytes, encoding: str = "utf-8") -> None:
        """Adds a new comment block to the end of the Skybrush file.

        Parameters:
            comment: the comment to add
            encoding: the encoding of the comment if it is a string; ignored when
                the comment is already a bytes object
        """
        if not isinstance(comment, bytes):
            comment = comment.encode(encoding)

        return await self.add_block(SkybrushBinaryFormatBlockType.COMMENT, comment)

    async def add_encoded_light_program(self, data: bytes) -> None:
        """Adds a new light program block to the end of the Skybrush file
        with the given light program.

        Parameters:
            data: the light program, encoded in Skybrush format
        """
        return await self.add_block(SkybrushBinaryFormatBlockType.LIGHT_PROGRAM, data)

    async def add_encoded_event_list(self, data: bytes) -> None:
        """Adds a new event list (such as a pyro program) to the end of
        the Skybrush file.

        Parameters:
            data: the event list to add, encoded in Skybrush format
        """
        return await self.add_block(SkybrushBinaryFormatBlockType.EVENT_LIST, data)

    async def add_encoded_rth_plan(self, data: bytes) -> None:
        """Adds a new return-to-home plan to the end of the Skybrush file.

        Parameters:
            data: the RTH plan to add, encoded in Skybrush format
        """
        return await self.add_block(SkybrushBinaryFormatBlockType.RTH_PLAN, data)

    async def add_trajectory(self, trajectory: TrajectorySpecification) -> None:
        """Adds a new trajectory block to the end of the Skybrush file
        with the given trajectory.

        Parameters:
            trajectory: the trajectory to add
        """
        scaling_factor = trajectory.propose_scaling_factor()
        if scaling_factor >= 128:
            raise RuntimeError(
                "Trajectory covers too large an area for a Skybrush binary show file"
            )

        chunks = [bytes([scaling_factor])]  # MSB is reserved as zero
        encoder = SegmentEncoder(scaling_factor)

        # .skyb files need absolute timestamps so we need to add a constant
        # segment in front if the takeoff time is nonzero; that's why we have
        # absolute=True here
        segments = trajectory.iter_segments(max_length=65, absolute=True)
        chunks.extend(encoder.iter_encode_multiple_segments(segments))

        return await self.add_block(
            SkybrushBinaryFormatBlockType.TRAJECTORY, b"".join(chunks)
        )

    async def add_encoded_yaw_setpoints(self, data: bytes) -> None:
        """Adds a yaw control block to the end of the Skybrush file
        with the given yaw setpoints.

        Parameters:
            data: the yaw setpoint list to add, encoded in Skybrush format
        """
        return await self.add_block(SkybrushBinaryFormatBlockType.YAW_CONTROL, data)

    async def blocks(
        self, rewind: bool | None = None, validate: bool | None = None
    ) -> AsyncGenerator[SkybrushBinaryFileBlock, None]:
        """Iterates over the blocks found in the file.

        Parameters:
            rewind: whether to rewind the stream to the beginning before
                iterating. `None` means to rewind if and only if the stream is
                seekable.
            validate: whether to validate the checksum of the file before
                iterating. `None` means to validate if and only if it has not
                been validated before at least once.
        """
        seekable: bool = self._fp.seekable()

        if rewind is None:
            rewind = seekable

        if rewind:
            await self._rewind()

        if validate is None:
            validate = not self._checksum_validated

        if validate:
            await self.validate_checksum()

        while True:
            data = self._fp.read(self._header_struct.size)
            # data = await self._fp.read(self._header_struct.size)
            if not data:
                # End of stream
                break

            block_type, length = self._header_struct.unpack(data)

            if seekable:
                offset = self._fp.tell()
                # offset = await self._fp.tell()
                reader = partial(_read_exactly, self._fp, length, offset=offset)
            else:
                reader = partial(_read_exactly, self._fp, length)

            block = SkybrushBinaryFileBlock(block_type, reader)
            if seekable:
                end_of_block = self._fp.tell()
                # end_of_block = await self._fp.tell()
                end_of_block += length
                yield block
                self._fp.seek(end_of_block)
                # await self._fp.seek(end_of_block)
            else:
                yield block
                if not block.consumed:
                    await block.read()

    @property
    def features(self) -> SkybrushBinaryFileFeatures:
        """Returns the feature flags of the file."""
        if self._version is None:
            raise RuntimeError("version header was not read yet")
        return self._features

    async def finalize(self) -> None:
        """Finalizes the file by updating its CRC block (if any)."""
        if not self._version:
            if not self._fp.seekable():
                raise RuntimeError(
                    "version number not known yet and the binary show file is not seekable"
                )

            pos = self._fp.tell()
            # pos = await self._fp.tell()
            try:
                await self._rewind()
            finally:
                self._fp.seek(pos)
                # await self._fp.seek(pos)

        await self._update_crc32()

    def get_buffer(self) -> IO[bytes]:
        """Returns the underlying buffer of the file if it is backed by an
        in-memory buffer.
        """
        if self._buffer:
            return self._buffer

        raise RuntimeError("file is not backed by an in-memory buffer")

    def get_contents(self) -> bytes:
        """Returns the contents of the underlying in-memory buffer of the file
        if it is backed by an in-memory buffer.

        Parameters:
            finalize: whether to finalize the contents before returning the
                result
        """
        if not self._buffer:
            raise RuntimeError("file is not backed by an in-memory buffer")
        return self._buffer.getvalue()

    async def read_all_blocks(
        self, rewind: bool | None = None, validate: bool | None = None
    ) -> list[SkybrushBinaryFileBlock]:
        """Reads and returns all the blocks found in the file.

        Parameters:
            rewind: whether to rewind the stream to the beginning before
                iterating. `None` means to rewind if and only if the stream is
                seekable.
            validate: whether to validate the checksum of the file before
                iterating. `None` means to validate if and only if it has not
                been validated before at least once.
        """
        gen = self.blocks(rewind=rewind, validate=validate)
        blocks: list[SkybrushBinaryFileBlock] = []

        async with aclosing(gen):
            async for block in gen:
                blocks.append(block)

        return blocks

    async def validate_checksum(self) -> None:
        """Validates the checksum of the file. Assumes that the file is
        seekable.

        No-op if the file header declares that the file has no checksum.

        Raises:
            RuntimeError: if the checksum of the file does not match the
                expected value
        """
        if not self.features & SkybrushBinaryFileFeatures.CRC32:
            return

        expected_crc = await self._get_expected_crc32()

        assert self._start_of_crc_bytes is not None

        position: int = self._fp.tell()
        # position: int = await self._fp.tell()
        try:
            self._fp.seek(self._start_of_crc_bytes)
            # await self._fp.seek(self._start_of_crc_bytes)
            observed_crc: bytes = await _read_exactly(self._fp, 4)
        finally:
            self._fp.seek(position)
            # await self._fp.seek(position)

        if observed_crc != expected_crc:
            expected = expected_crc.hex()
            observed = observed_crc.hex()
            raise RuntimeError(f"CRC error, expected {expected}, got {observed}")

        self._checksum_validated = True

    @property
    def version(self) -> int:
        """Returns the version number of the file."""
        if self._version is None:
            raise RuntimeError("version header was not read yet")
        return self._version

    async def _get_expected_crc32(self) -> bytes:
        """Returns the expected CRC32 checksum of the file as bytes, in little
        endian format, or all-zeros if the file header declares that the file
        needs no checksum.
        """
        if not self.features & SkybrushBinaryFileFeatures.CRC32:
            return b"\x00\x00\x00\x00"

        if not self._fp.seekable():
            raise RuntimeError("binary show file is not seekable")

        assert self._start_of_crc_bytes is not None

        position: int = self._fp.tell()
        # position: int = await self._fp.tell()
        try:
            expected_crc = 0

            header = await _read_exactly(self._fp, self._start_of_crc_bytes, offset=0)
            expected_crc = crc32(header, expected_crc)

            await _read_exactly(self._fp, 4)  # skip old CRC, assume zeros
            expected_crc = crc32(b"\x00\x00\x00\x00", expected_crc)

            while True:
                block = self._fp.read(4096)
                # block = await self._fp.read(4096)
                if block:
                    expected_crc = crc32(block, expected_crc)
                if len(block) < 4096:
                    break
        finally:
            self._fp.seek(position)
            # await self._fp.seek(position)

        return expected_crc.to_bytes(4, "little", signed=False)

    async def _update_crc32(self) -> None:
        """Updates the CRC32 checksum of the file if it has one."""
        if not self.features & SkybrushBinaryFileFeatures.CRC32:
            return

        expected_crc = await self._get_expected_crc32()

        assert self._start_of_crc_bytes is not None

        position: int = self._fp.tell()
        # position: int = await self._fp.tell()
        try:
            self._fp.seek(self._start_of_crc_bytes)
            self._fp.write(expected_crc)
            # await self._fp.seek(self._start_of_crc_bytes)
            # await self._fp.write(expected_crc)
        finally:
            self._fp.seek(position)


class SegmentEncoder:
    """Encoder class for trajectory segments in the Skybrush binary show file
    format.
    """

    _point_struct: ClassVar[Struct] = Struct("<hhhh")
    _header_struct: ClassVar[Struct] = Struct("<BH")

    _scale: float

    def __init__(self, scale: float = 1):
        """Constructor.

        Parameters:
            scale: the scaling factor of the trajectory block; the real
                coordinates are multiplied by 1000 and then divided by this
                factor before rounding them to an integer that is then stored
                in the file. The scaling factor does not apply to the yaw;
                yaw angles are always encoded in 1/10th of degrees.
        """
        self._scale = 1000 / scale

    def encode_point(self, point: Point, yaw: float = 0.0) -> bytes:
        """Encodes the X, Y and Z coordinates of a point, followed by the given
        yaw coordinate.

        Args:
            point: the point to encode
            yaw: an optional yaw value to encode. Currently ignored; we have
                migrated to using separate yaw control blocks.

        Returns:
            the encoded representation of the point
        """
        x, y, z = self._scale_point(point)
        yaw = self._scale_yaw(yaw)
        return self._point_struct.pack(x, y, z, yaw)

    def encode_segment(self, segment: TrajectorySegment) -> bytes:
        """Encodes the control points and the end point of the given segment.

        Note that the start point of the segment is assumed to be identical to
        the end point of the previous segment, therefore the start point will
        not be encoded.

        Args:
            segment: the segment to encode

        Returns:
            the encoded representation of the control points and the end point
            of the segment
        """
        if not segment.has_control_points:
            # This is easier
            pass

        duration = floor(segment.duration * 1000)
        if duration < 0 or duration > 65535:
            raise RuntimeError(
                f"trajectory segment must be in the range 0-65535 msec, got {duration} msec"
            )

        xs, ys, zs = zip(*(self._scale_point(point) for point in segment.points))
        x_format, xs = self._encode_coordinate_series(xs)
        y_format, ys = self._encode_coordinate_series(ys)
        z_format, zs = self._encode_coordinate_series(zs)

        header = self._header_struct.pack(
            x_format | (y_format << 2) | (z_format << 4), duration
        )

        parts = [header]
        parts.extend(xs)
        parts.extend(ys)
        parts.extend(zs)

        return b"".join(parts)

    def encode_multiple_segments(self, segments: Iterable[TrajectorySegment]) -> bytes:
        """Encodes the start point, the control points and the end point of multiple
        segments that constitute a continuous curve.

        It is assumed that the start point of each segment is identical to the
        end point of the previous segment, therefore we will only encode the
        start point of the first segment.

        Args:
            segments: the segments to encode

        Returns:
            the encoded representation of the segments
        """
        return b"".join(self.iter_encode_multiple_segments(segments))

    def iter_encode_multiple_segments(
        self,
        segments: Iterable[TrajectorySegment],
    ) -> Iterable[bytes]:
        """Iteratively encodes an iterable of trajectory segments that are
        assumed to constitute a continuous curve.

        It is assumed that the start point of each segment is identical to the
        end point of the previous segment, therefore we will only encode the
        start point of the first segment.

        Args:
            segments: the segments to encode

        Yields:
            the representation of the first point of the first segment, followed by
            the representation of each segment without its first point. (Note that
            the last point of each segment is the same as the first point of the
            next segment so the encoding does not lose information).
        """
        first = True
        for segment in segments:
            if first:
                # Encode the start point of the trajectory
                yield self.encode_point(segment.start)
                first = False

            # Encode the segment without its start point
            yield self.encode_segment(segment)

    def _encode_coordinate_series(self, xs: Sequence[int]) -> tuple[int, list[bytes]]:
        first, *xs = xs
        if all(x == first for x in xs):
            # segment is constant, this is easy
            return 0, [b""]

        if len(xs) == 2:
            # segment is a quadratic Bezier curve, we need to promote it to
            # cubic first
            xs_float = ((first + 2 * xs[0]) / 3, (2 * xs[0] + xs[1]) / 3, xs[1])
            xs = [int(round(x)) for x in xs_float]

        coords = [x.to_bytes(2, byteorder="little", signed=True) for x in xs]
        if len(xs) == 1:
            # segment is linear
            return 1, coords

        if len(xs) == 3:
            # segment is a cubic Bezier curve
            return 2, coords

        if len(xs) == 7:
            # segment is a 7D polynomial curve
            return 3, coords

        # TODO(ntamas): convert 4-5-6D curves to 7D ones
        raise NotImplementedError(f"{len(xs)}D curves not implemented yet")

    def _scale_point(self, point: Point) -> tuple[int, int, int]:
        # We always need to round with int() here, we cannot use round(). The
        # reason is that the scaling factor was determined in a way that it is
        # guaranteed that we fit into 2 bytes with the values rounded with
        # int() but it is not guaranteed if we round with round(). Example:
        # an extremum of 131070 yields a scaling factor of 4, so
        # self._scale = 0.25. In this case, round(131070 * self._scale) = 32768,
        # which does not fit.
        return (
            int(point[0] * self._scale),
            int(point[1] * self._scale),
            int(point[2] * self._scale),
        )

    def _scale_yaw(self, yaw: float) -> int:
        # We can safely use round() here as this part won't suffer from the same
        # problems as the one outlined in _scale_points()
        yaw = round((yaw % 360) * 10)
        return yaw - 3600 if yaw >= 3600 else yaw

