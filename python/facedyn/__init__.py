"""facedyn from Python: muscle-driven face animation from motion capture.

The same core as the ``facedyn`` command line and the page (one ``Study``: read a recording, prepare
it, invert it frame by frame into the commands of a physical face model, replay it), with options as
keyword arguments, arrays as NumPy arrays and the report as a dict. Figures are the CLI's to the bit.

    >>> import facedyn
    >>> study = facedyn.read("JawMoCap.trc")
    >>> study.prepare(frame_range=[0, 299], held_out=["Mouth_UpR1"])   # doctest: +SKIP
    >>> study.invert(progress=lambda done, total: print(done, total))  # doctest: +SKIP
    >>> study.commands.shape                                            # doctest: +SKIP
    (300, 20)

Options are the core's own (``docs/cli.md`` lists them; a field the core does not know, or a value out
of its bounds, raises :class:`FacedynError` naming it). Units: millimetres for positions, degrees for
the jaw's angle, commands between the bounds (0 … 1 by default).
"""

from __future__ import annotations

import json
import os
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np

from ._facedyn import FacedynError, core_version
from ._facedyn import Study as _Study

__all__ = ["Study", "read", "FacedynError", "MODEL_VERSION"]

#: The model version stimulus links carry (a link of another version is refused by the page).
MODEL_VERSION: str = core_version()

Progress = Callable[[int, int], Optional[bool]]


def _array(raw: bytes, shape: Tuple[int, ...]) -> np.ndarray:
    """Little-endian f64 bytes from the core as a writeable array of ``shape``."""
    return np.frombuffer(raw, dtype="<f8").reshape(shape).copy()


class Study:
    """One recording, its preparation and its inversion on one face.

    Args:
        config: a model config as a dict or JSON text (``{"version": 1}`` is the default face);
            ``None`` for the default face.
        muscles: ``"face"`` (the whole face, 20 controls), ``"paper"`` (the paper's 7) or
            ``"face-bilateral"`` (each control's right and left halves apart, 40).
    """

    def __init__(self, config: Union[None, str, Dict[str, Any]] = None, *, muscles: Optional[str] = None):
        text = json.dumps(config) if isinstance(config, dict) else config
        self._s = _Study(text, muscles)
        self.recording: Dict[str, Any] = {}
        self.preparation: Dict[str, Any] = {}
        self.stopped: Optional[str] = None

    def read(self, path: Union[str, os.PathLike], *, format: str = "auto", rate_hz: Optional[float] = None) -> Dict[str, Any]:
        """Reads a marker file (C3D, TRC, NDI export or float file, CSV; ``format="auto"`` sniffs the
        content). ``rate_hz`` is for a CSV without times. Returns the recording's summary (``names``,
        ``rate_hz``, ``frames``, ``units``, ``warnings``, ``not_markers``) and keeps it as
        ``self.recording``. A file the core cannot read raises :class:`FacedynError` with its message."""
        path = os.fspath(path)
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise FacedynError(f"{path}: {e.strerror}") from e
        self.recording = json.loads(self._s.import_bytes(data, path, format, rate_hz))
        self.preparation, self.stopped = {}, None
        return self.recording

    def prepare(self, *, test_split: Optional[float] = None, profile: Union[None, str, Dict[str, Any]] = None, **options: Any) -> Dict[str, Any]:
        """Prepares the recording for the inversion: head motion, gaps, resampling, the face's axes,
        the markers matched to the face's nodes, the jaw. ``options`` are ``PrepareOptions``' fields
        (e.g. ``frame_range=[0, 299]``, ``held_out=["Mouth_UpR1"]``, ``head=[...]``, ``jaw=[...]``,
        ``jaw_dof=3``, ``lowpass_hz=12``, ``amplitude=1.5``); none = what ``facedyn invert FILE`` does.
        ``test_split``: the last fraction of frames, after a 1-s gap, kept out of every fit (the report
        then gives the training and test parts apart). ``profile``: a talker's profile (the JSON of
        ``facedyn calibrate --out``, as text or a dict). Returns what the preparation chose."""
        self._s.set_test_split(test_split)
        self._s.set_profile_json(json.dumps(profile) if isinstance(profile, dict) else profile)
        self.preparation = json.loads(self._s.prepare(json.dumps(options)))
        self.stopped = None
        return self.preparation

    def invert(self, *, progress: Optional[Progress] = None, every: int = 10, **options: Any) -> Dict[str, Any]:
        """Inverts every prepared frame into commands (and the jaw, when the recording has no jaw
        markers). ``options`` are ``InversionOptions``' fields (e.g. ``solver="powell"``,
        ``w_change=1e-7``, ``max_evals_per_frame=40``); none = the CLI's defaults. ``progress(done,
        total)`` is called every ``every`` frames and at the end; returning ``False`` (or raising, or
        Ctrl-C) stops the inversion there, keeping the frames solved. Returns the report (as
        :meth:`report`)."""
        self.stopped = self._s.invert(json.dumps(options), progress, every)
        return self.report()

    def calibrate(
        self,
        *,
        gain_rounds: int = 2,
        corrective: bool = True,
        tissue: bool = True,
        progress: Optional[Callable[[str, float], Optional[bool]]] = None,
        **options: Any,
    ) -> Dict[str, Any]:
        """Calibrates the face to the talker on the prepared recording's training part (all of it
        without a test split): with ``tissue``, the muscle layer's and the volume's stiffness softened
        step by step while the training RMS falls; ``gain_rounds`` rounds of strength gains per
        control (0 … 5); then,
        with ``corrective``, a correction linear in the commands and the jaw learned on the training
        residuals (added after the inversion). ``options`` are the inversions' (as :meth:`invert`).
        ``progress(stage, fraction)`` after each stage; ``False`` cancels (the study keeps the profile
        it had). Returns ``{"profile", "rounds", "frames"}``; the profile stays applied, so the next
        :meth:`invert` runs on the calibrated face (what ``facedyn invert --calibrate`` does)."""
        calibrate = json.dumps({"gain_rounds": gain_rounds, "corrective": corrective, "tissue": tissue})
        return json.loads(self._s.calibrate(json.dumps(options), calibrate, progress))

    @property
    def profile(self) -> Optional[Dict[str, Any]]:
        """The talker's profile applied (from :meth:`calibrate` or ``prepare(profile=…)``), if any;
        ``json.dumps`` of it is what ``facedyn calibrate --out`` writes."""
        text = self._s.profile_json()
        return json.loads(text) if text else None

    @property
    def controls(self) -> List[str]:
        """The controls' names: the columns of :attr:`commands`."""
        return self._s.control_names()

    @property
    def commands(self) -> np.ndarray:
        """The solved commands, shape (frames, controls)."""
        return _array(*self._s.commands())

    @property
    def jaw(self) -> np.ndarray:
        """The jaw per solved frame, shape (frames, 3): angle (degrees, positive opens the mouth),
        protrusion and lateral shift (mm)."""
        return _array(*self._s.jaw())

    def nodes(self, which: str = "markers", *, rate_hz: Optional[float] = None) -> Tuple[List[str], np.ndarray]:
        """The resynthesised skin: the inverted commands replayed from rest, positions in mm in the
        model's frame (x to the talker's left, y up, z forward), shape (frames, points, 3), at the
        recording's rate or ``rate_hz``. ``which``: ``"markers"`` (the nodes matched to the markers,
        under the markers' names), ``"all"`` (every skin node, ``N<id>``) or a region (``lips``,
        ``jaw``, ``cheeks``, ``brows``). With a talker's profile (``calibrate``, ``profile=``), its
        corrective is added, as the report's figures add it. Returns (names, positions)."""
        names, _rate, raw, shape = self._s.resynthesised(which, rate_hz)
        return names, _array(raw, shape)

    def report(self) -> Dict[str, Any]:
        """The report of ``facedyn invert --json``: RMS per frame in the talker's mm, Table III
        (``report["evaluation"]["table3"]``), ρ per marker, the preparation's choices, the jaw, the
        training and test parts with a test split (docs/report.md)."""
        return json.loads(self._s.report_json())

    def diagnose(self) -> Dict[str, Any]:
        """What limits the fit, as ``facedyn diagnose`` measures it (docs/inversion.md): the
        preparation's own noise (the head set's non-rigidity, the jaw markers off a rigid mandible),
        the static reach on the widest training frames with the command bound raised, the model-on-data
        slope per axis, what a corrective linear in the commands would take off the test part, and
        what the muscles can add to the jaw (``muscle_reach``: the jaw alone, and its residual fitted
        by the muscles' directions pulling and of either sign). Needs ``prepare(test_split=…)`` and every frame inverted."""
        return json.loads(self._s.diagnose_json())

    def link(self) -> Optional[str]:
        """The stimulus link that replays this inversion in the page: append it after ``#`` to the
        page's address. ``None`` when the model's muscles are not a set links know."""
        return self._s.stimulus_link()


def read(path: Union[str, os.PathLike], *, format: str = "auto", rate_hz: Optional[float] = None, config: Union[None, str, Dict[str, Any]] = None, muscles: Optional[str] = None) -> Study:
    """A :class:`Study` on the default face (or ``config``/``muscles``) with the file at ``path`` read."""
    s = Study(config, muscles=muscles)
    s.read(path, format=format, rate_hz=rate_hz)
    return s
