"""rotor: small-oscillation dynamics of supercritical rotors, from Python.

Every analysis of the ``rotor`` command line, with numpy arrays in and out::

    import rotor
    m = rotor.Model("ggg-tilt")
    modes = m.modes(spin=2.0)          # s, freq_hz, nr_weight, shapes, ...
    c = m.campbell(from_=0, to=10, points=400)
    H = m.response(2.0, "a_x", "dR_io", freqs=np.logspace(-2, 1, 500)).H

Each method runs the command of the same name exactly as ``rotor`` runs it:
the same option checks (a bad value raises ``ValueError`` with the command
line's message), the same analyses, the same numbers as its ``--json`` or CSV
output. Keyword arguments are the command's options with ``-`` written ``_``
(``--input-frame`` is ``input_frame``; ``--from`` is ``from_``, as ``from`` is
a Python keyword). Units are those of the model file; frequencies and spins
are in Hz, growth rates (Re s) in 1/s.

A model file that does not compile raises :class:`ModelError`. Ctrl-C stops
a long call (a Campbell sweep stops between two spins) and raises
``KeyboardInterrupt``; the GIL is released while the engine runs.
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from . import _rotor
from ._rotor import ModelError

__all__ = [
    "ModelError",
    "Model",
    "Param",
    "models",
    "symbolic",
    "Result",
    "StateSpace",
    "Symbolic",
]

# Options given several times (`--grid A=… --grid B=…`); a list for any
# other option is written comma-separated (`--freq 1,2,3`).
_REPEATED = {"grid", "log", "offset", "at", "impulse", "force", "inertial_force", "set"}


def _num(v: Any) -> str:
    """A number as the command line reads it back bit for bit."""
    if isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{v!r} is a bool, not a number")
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def _value(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        return ",".join(_value(x) for x in np.asarray(v, dtype=object).ravel())
    return _num(v)


def _options(opts: Mapping[str, Any]) -> list[str]:
    """Keyword arguments as command-line options: ``input_frame="inertial"``
    is ``--input-frame inertial``, ``True`` a flag, ``None`` and ``False``
    nothing, a dict of a repeated option ``--at x=0 --at y=1``."""
    out: list[str] = []
    for key, v in opts.items():
        if v is None or v is False:
            continue
        name = key.rstrip("_")
        flag = "--" + name.replace("_", "-")
        if v is True:
            out.append(flag)
        elif name in _REPEATED:
            items = (
                [f"{k}={_value(x)}" for k, x in v.items()]
                if isinstance(v, Mapping)
                else [v]
                if isinstance(v, str)
                else list(v)
            )
            for item in items:
                out += [flag, _value(item)]
        else:
            out += [flag, _value(v)]
    return out


def _rows(columns: Any) -> list[dict]:
    """Columns (a dict of equal-length arrays, as lists of like JSON objects
    arrive) back as a list of rows; an empty list stays empty."""
    if isinstance(columns, list):
        return columns
    n = len(next(iter(columns.values())))
    return [{k: (v[i] if not isinstance(v, dict) else {a: b[i] for a, b in v.items()})
             for k, v in columns.items()} for i in range(n)]


def _complex(pairs: Any) -> np.ndarray:
    """An array whose last axis is (Re, Im) as a complex array."""
    a = np.asarray(pairs, dtype=float)
    if a.size == 0:
        return np.zeros(a.shape[:-1] if a.ndim > 1 else (0,), dtype=complex)
    return a[..., 0] + 1j * a[..., 1]


def _strings(column: Any) -> list:
    """A column of strings (or of nulls only, which arrives as NaN) as a
    list with None for the missing ones."""
    if isinstance(column, np.ndarray):
        return [None] * len(column)
    return [c if c not in ("", None) else None for c in column]


def models() -> list[str]:
    """The names of the bundled models (``rotor models``)."""
    return list(_rotor.models())


class Result:
    """The answer of one analysis: its fields as attributes (numpy arrays for
    numbers), the command's whole JSON object as ``raw``."""

    _fields: tuple[str, ...] = ()

    def __init__(self, raw: Any = None, **fields: Any) -> None:
        self.raw = raw
        for k, v in fields.items():
            setattr(self, k, v)
        self._fields = tuple(fields)

    def __getitem__(self, key: str) -> Any:
        return getattr(self, key)

    def keys(self) -> tuple[str, ...]:
        return self._fields

    def __repr__(self) -> str:
        def short(v: Any) -> str:
            if isinstance(v, np.ndarray):
                return f"array{v.shape}" if v.ndim != 1 or v.size > 6 else np.array2string(v, precision=6)
            if isinstance(v, (list, tuple)) and len(v) > 6:
                return f"[{len(v)} items]"
            if isinstance(v, dict) and len(v) > 6:
                return f"{{{len(v)} keys}}"
            return repr(v)

        body = ", ".join(f"{k}={short(getattr(self, k))}" for k in self._fields)
        return f"{type(self).__name__}({body})"


class Param:
    """A parameter of a model: its value in this model, default, unit and the
    range the model accepts (``range_text`` in the model file's notation,
    ``range`` as ``(lo, hi, lo_closed, hi_closed)``; None when unbounded)."""

    def __init__(self, d: Mapping[str, Any]) -> None:
        self.name: str = d["name"]
        self.value: float = d["value"]
        self.default: float = d["default"]
        self.unit: str = d["unit"]
        self.range: Optional[tuple] = d["range"]
        self.range_text: Optional[str] = d["range_text"]

    def __repr__(self) -> str:
        rng = f", range {self.range_text}" if self.range_text else ""
        unit = f" {self.unit}" if self.unit else ""
        return f"Param({self.name} = {self.value!r}{unit}{rng})"


class Params:
    """The parameters of a model: ``m.params["Q"]`` is a :class:`Param`;
    ``names``, ``values``, ``defaults``, ``units`` and ``ranges`` list them
    in the model's order (``values`` and ``defaults`` as arrays)."""

    def __init__(self, params: Iterable[Param]) -> None:
        self._by_name = {p.name: p for p in params}

    def __getitem__(self, name: str) -> Param:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{name!r} is not a parameter; valid: {', '.join(self._by_name)}") from None

    def __iter__(self):
        return iter(self._by_name)

    def __len__(self) -> int:
        return len(self._by_name)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def items(self):
        return self._by_name.items()

    def as_dict(self) -> dict[str, float]:
        """Name → value."""
        return {n: p.value for n, p in self._by_name.items()}

    @property
    def names(self) -> list[str]:
        return list(self._by_name)

    @property
    def values(self) -> np.ndarray:
        return np.array([p.value for p in self._by_name.values()])

    @property
    def defaults(self) -> np.ndarray:
        return np.array([p.default for p in self._by_name.values()])

    @property
    def units(self) -> list[str]:
        return [p.unit for p in self._by_name.values()]

    @property
    def ranges(self) -> list[Optional[str]]:
        return [p.range_text for p in self._by_name.values()]

    def __repr__(self) -> str:
        return "Params(\n" + "".join(f"  {p!r},\n" for p in self._by_name.values()) + ")"


class StateSpace(Result):
    """The state-space form ẋ = A x + B u, y = C x + D u at one spin, with the
    names of states, inputs and outputs (``rotor statespace``)."""

    def to_control(self) -> Any:
        """This system as a ``control.StateSpace`` (python-control), with its
        named inputs, outputs and states (a ``.`` in a name written ``_``,
        as python-control takes no ``.``: ``dR_io.x`` is ``dR_io_x``)."""
        try:
            import control
        except ImportError as e:  # pragma: no cover - depends on the machine
            raise ImportError("to_control() needs python-control: pip install control") from e
        # python-control's signal names take no `.`: `dR_io.x` is `dR_io_x`.
        def name(s: str) -> str:
            return s.replace(".", "_")

        return control.ss(
            self.A, self.B, self.C, self.D,
            inputs=[name(s) for s in self.inputs], outputs=[name(s) for s in self.outputs],
            states=[name(s) for s in self.states],
        )


class Symbolic(Result):
    """A derived quantity in closed form (``rotor symbolic``): ``entries``
    (rows of strings in the model-file syntax), ``latex`` (the whole as
    LaTeX, shown by notebooks), ``definitions``."""

    def _repr_latex_(self) -> str:
        return "$$" + self.latex + "$$"

    def __str__(self) -> str:
        return self.text


class Model:
    """A model: bundled (``Model("ggg-tilt")``, see :func:`models`) or a model
    file (``Model.from_file(path)``, compiled at run time, no Rust needed),
    with parameter overrides (:meth:`with_params`). Immutable: overrides give
    a new model."""

    def __init__(self, name: str = "ggg", *, _file: Optional[str] = None,
                 _set: Optional[dict] = None) -> None:
        self._name = name
        self._file = _file
        self._set: dict[str, str] = dict(_set or {})
        self._info = _rotor.load(name, _file, self._set_args())

    @classmethod
    def from_file(cls, path: "os.PathLike[str] | str") -> "Model":
        """A model file, compiled and interpreted at run time (``--model-file``).
        Raises :class:`ModelError` (with ``code``, ``file``, ``line``, ``col``)
        when it does not compile. The file is read again by each analysis, as
        the command line does; it is compiled again only when it changed."""
        return cls("ggg", _file=os.fspath(path))

    def _set_args(self) -> list[str]:
        return [f"{k}={v}" for k, v in self._set.items()]

    def _model_args(self) -> list[str]:
        src = ["--model-file", self._file] if self._file else ["--model", self._name]
        for s in self._set_args():
            src += ["--set", s]
        return src

    def __repr__(self) -> str:
        src = f"from_file({self._file!r})" if self._file else f"({self._info['name']!r})"
        sets = ", ".join(f"{k}={v}" for k, v in self._set.items())
        return f"Model{src}" + (f".with_params({sets})" if sets else "")

    # -- description ---------------------------------------------------------

    @property
    def name(self) -> str:
        return self._info["name"]

    @property
    def title(self) -> str:
        return self._info["title"]

    @property
    def frame(self) -> str:
        """``"rotating"`` or ``"lab"``: the frame the model is written in."""
        return self._info["frame"]

    @property
    def units(self) -> Optional[str]:
        """``"cgs"``, ``"si"`` or None: the unit system the model declares."""
        return self._info["units"]

    @property
    def coordinates(self) -> list[str]:
        return list(self._info["coordinates"])

    @property
    def inputs(self) -> list[str]:
        """The force amplitudes that may be inputs (``--input``, ``--inputs``)."""
        return list(self._info["inputs"])

    @property
    def reports(self) -> dict[str, int]:
        """The reports (outputs) with their dimension (3 for a vector)."""
        return dict(self._info["reports"])

    @property
    def damping(self) -> list[str]:
        return list(self._info["damping"])

    @property
    def params(self) -> Params:
        """The free parameters: value (with the overrides), default, unit, range."""
        return Params(Param(p) for p in self._info["params"])

    @property
    def derived(self) -> dict[str, tuple[str, float]]:
        """The derived parameters: name → (formula, value)."""
        return {n: (f, v) for n, f, v in self._info["derived"]}

    def with_params(self, **values: float) -> "Model":
        """A new model with these parameter values (``--set NAME=VALUE``), e.g.
        ``m.with_params(Q=math.inf, Lambda=1.0)``. Names and ranges are checked
        now: ValueError with the command line's message otherwise."""
        merged = dict(self._set)
        for k, v in values.items():
            merged[k] = _num(v)
        return Model(self._name, _file=self._file, _set=merged)

    # -- running -------------------------------------------------------------

    def _json(self, command: str, **opts: Any) -> Any:
        argv = [command, *self._model_args(), *_options(opts), "--json"]
        (obj,) = _rotor.run(argv)
        return obj

    def _files(self, command: str, files: Mapping[str, str], **opts: Any) -> dict[str, dict]:
        """Run a command that writes CSV files, into a temporary folder, and
        read them back as columns."""
        with tempfile.TemporaryDirectory(prefix="rotor-") as d:
            paths = {opt: os.path.join(d, name) for opt, name in files.items()}
            argv = [command, *self._model_args()]
            for opt, p in paths.items():
                argv += [opt, p]
            argv += _options(opts)
            _rotor.run(argv)
            out = {}
            for opt, p in paths.items():
                with open(p, encoding="utf-8") as f:
                    out[opt] = _rotor.read_csv(f.read())
            return out

    # -- one spin ------------------------------------------------------------

    def equilibrium(self, spin: float) -> Result:
        """The equilibrium at spin ν_s (Hz): ``q`` (by ``coordinates``),
        ``residual_norm``, ``newton_iterations``."""
        j = self._json("matrices", spin=spin)
        mj = self._json("modes", spin=spin)
        return Result(mj, spin_hz=j["spin_hz"], coordinates=list(j["coordinates"]),
                      q=np.asarray(j["equilibrium"], dtype=float),
                      residual_norm=mj["residual_norm"],
                      newton_iterations=mj["newton_iterations"])

    def matrices(self, spin: float) -> Result:
        """M, A2, C2, A1, B1 (n × n) and the state matrix A (2n × 2n) at the
        equilibrium at spin ν_s (``rotor matrices``)."""
        j = self._json("matrices", spin=spin)
        return Result(j, spin_hz=j["spin_hz"], coordinates=list(j["coordinates"]),
                      equilibrium=np.asarray(j["equilibrium"], dtype=float),
                      **{k: np.asarray(j[k], dtype=float) for k in ("M", "A2", "C2", "A1", "B1", "A")})

    def modes(self, spin: float) -> Result:
        """The normal modes at spin ν_s (``rotor modes``), arrays over the modes:
        ``s`` (complex eigenvalue, 1/s), ``freq_hz`` (signed, non-rotating
        frame), ``freq_rot_hz``, ``nr_weight`` (the lab weight: the share of
        the pair's motion the laboratory sees at ``freq_hz``; below 1e-3 an
        image), ``whirl``, ``label``, ``shapes`` (complex, modes × coordinates,
        largest = 1), ``energy_shares`` (body → array); and ``equilibrium``,
        ``stable``, ``max_growth``, ``instability``."""
        j = self._json("modes", spin=spin)
        ms = j["modes"]
        if isinstance(ms, list):  # a model with no modes
            ms = {k: np.zeros(0) for k in ("re", "im", "freq_hz", "freq_rot_hz", "nr_weight")}
            ms.update(whirl=[], label=[], shape=np.zeros((0, 0, 2)), energy_shares={})
        return Result(
            j, spin_hz=j["spin_hz"], coordinates=list(j["coordinates"]),
            s=np.asarray(ms["re"]) + 1j * np.asarray(ms["im"]),
            freq_hz=np.asarray(ms["freq_hz"]), freq_rot_hz=np.asarray(ms["freq_rot_hz"]),
            nr_weight=np.asarray(ms["nr_weight"], dtype=float),
            whirl=list(ms["whirl"]), label=_strings(ms["label"]),
            shapes=_complex(ms["shape"]),
            energy_shares=dict(ms["energy_shares"]) if isinstance(ms["energy_shares"], dict) else ms["energy_shares"],
            equilibrium=np.asarray(j["equilibrium"], dtype=float),
            stable=j["stable"], max_growth=j["max_growth"], instability=j["instability"],
        )

    def statespace(self, spin: float, inputs: Optional[Sequence[str]] = None,
                   outputs: Optional[Sequence[str]] = None) -> StateSpace:
        """The state-space form at spin ν_s (``rotor statespace``): ``A B C D``,
        ``states``, ``inputs``, ``outputs``; ``.to_control()`` for python-control.
        Default: every input, every report."""
        j = self._json("statespace", spin=spin, inputs=inputs, outputs=outputs)

        def mat(k: str, r: int, c: int) -> np.ndarray:
            return np.asarray(j[k], dtype=float).reshape(r, c)

        n, m, p = len(j["states"]), len(j["inputs"]), len(j["outputs"])
        return StateSpace(j, spin_hz=j["spin_hz"], states=list(j["states"]),
                          inputs=list(j["inputs"]), outputs=list(j["outputs"]),
                          A=mat("A", n, n), B=mat("B", n, m), C=mat("C", p, n), D=mat("D", p, m),
                          equilibrium=np.asarray(j["equilibrium"], dtype=float))

    def response(self, spin: float, input: str, output: str,
                 freqs: Optional[Iterable[float]] = None, *, from_: Optional[float] = None,
                 to: Optional[float] = None, points: Optional[int] = None,
                 spacing: Optional[str] = None, input_frame: Optional[str] = None) -> Result:
        """The frequency response of the report ``output`` to the input
        ``input`` at spin ν_s (``rotor response``): ``f_hz`` and ``H``
        (complex, frequencies × components). ``freqs`` (Hz) is ``--freq``;
        or ``from_``, ``to``, ``points``, ``spacing``. ``input_frame=
        "inertial"``: the input fixed in the non-rotating frame, the output
        read there; ``H`` is then the direct term (frequencies × the output's
        X, Y) and ``terms`` gives, for each frequency, every term by kind
        (``direct``, ``image_lower``, ...) as ``(f_hz, H)``."""
        if freqs is not None and input_frame in (None, "rotating") and \
                from_ is None and to is None and points is None and spacing is None:
            # The same run, its numbers handed back as an array (for many
            # frequencies the JSON would cost more than the analysis).
            f = np.ascontiguousarray(np.asarray(freqs, dtype=float).ravel())
            comps, h = _rotor.response_h(self._name, self._file, self._set_args(),
                                         float(spin), input, output, f)
            return Result(None, spin_hz=float(spin), frame=self._info["frame"], input=input,
                          output=output, components=list(comps), f_hz=f, H=h)
        j = self._json("response", spin=spin, input=input, output=output,
                       freq=None if freqs is None else np.asarray(freqs, dtype=float),
                       from_=from_, to=to, points=points, spacing=spacing,
                       input_frame=input_frame)
        pts = j["points"]
        if "terms" not in pts:
            return Result(j, spin_hz=j["spin_hz"], frame=j["frame"], input=j["input"],
                          output=j["output"], components=list(j["components"]),
                          f_hz=np.asarray(pts["f_hz"]), H=_complex(pts["H"]))
        terms = [_rows(t) for t in pts["terms"]]
        per_f = [{t["kind"]: (float(t["f_hz"]), _complex(t["H"])) for t in ts} for ts in terms]
        return Result(j, spin_hz=j["spin_hz"], frame=j["frame"], input=j["input"],
                      input_pair=list(j["input_pair"]), output=j["output"],
                      components=list(j["components"]), f_hz=np.asarray(pts["f_hz"]),
                      H=np.stack([t["direct"][1] for t in per_f]), terms=per_f)

    def noise(self, spin: float, output: str, freqs: Optional[Iterable[float]] = None, *,
              component: Optional[str] = None, temperature: Optional[float] = None,
              from_: Optional[float] = None, to: Optional[float] = None,
              points: Optional[int] = None, spacing: Optional[str] = None,
              refer_to: Optional[str] = None, signal: Optional[str] = None) -> Result:
        """The thermal noise of a report's component at spin ν_s (``rotor
        noise``), by fluctuation–dissipation: ``f_hz``, ``psd`` and ``asd``
        (total), ``terms`` (damping source → PSD array), and with
        ``refer_to`` the ``referred_asd``."""
        j = self._json("noise", spin=spin, output=output, component=component,
                       temperature=temperature,
                       freq=None if freqs is None else np.asarray(freqs, dtype=float),
                       from_=from_, to=to, points=points, spacing=spacing,
                       refer_to=refer_to, signal=signal)
        pts = j["points"]
        fields = {k: (dict(v) if isinstance(v, dict) else np.asarray(v)) for k, v in pts.items()}
        return Result(j, spin_hz=j["spin_hz"], output=j["output"],
                      temperature_k=j["temperature_k"], **fields)

    def sensitivity(self, spin: float, params: Optional[Sequence[str]] = None) -> Result:
        """Exact derivatives of every mode at spin ν_s by the parameters
        (``rotor sensitivity``): ``freq_hz``, ``s`` and, by parameter name,
        ``d_freq_hz`` and ``d_re`` arrays over the modes."""
        j = self._json("sensitivity", spin=spin, params=params)
        ms = j["modes"]
        fields = {k: (dict(v) if isinstance(v, dict) else np.asarray(v) if isinstance(v, np.ndarray) else v)
                  for k, v in ms.items() if k not in ("re", "im")}
        return Result(j, spin_hz=j["spin_hz"], params=list(j["params"]),
                      s=np.asarray(ms["re"]) + 1j * np.asarray(ms["im"]), **fields)

    def symbolic(self, what: str, **opts: Any) -> Symbolic:
        """``rotor.symbolic(self, what, ...)``."""
        return symbolic(self, what, **opts)

    # -- sweeps --------------------------------------------------------------

    def campbell(self, from_: float = 0.0, to: float = 10.0, points: int = 400, *,
                 spins: Optional[Iterable[float]] = None, strict: bool = False) -> Result:
        """The Campbell diagram (``rotor campbell``): the modes tracked over
        ``points`` spins from ``from_`` to ``to`` (Hz), or over the given
        ``spins`` (Hz, increasing), as the command tracks them. Arrays spins × tracked modes: ``freq_hz`` (signed, non-rotating),
        ``growth`` (Re s, 1/s), ``weight`` (the lab weight), ``whirl`` and
        ``label`` (strings, None where absent); ``spins`` (Hz)."""
        # The command's sweep, handed back as arrays (not through its CSV);
        # `points` is parsed as the command line parses `--points`.
        given = None if spins is None else [float(s) for s in np.asarray(spins, dtype=float).ravel()]
        c = _rotor.campbell_sweep(self._name, self._file, self._set_args(), float(from_),
                                  float(to), _num(points), given, bool(strict))

        def words(rows: list) -> np.ndarray:
            a = np.empty((len(rows), c["freq_hz"].shape[1]), dtype=object)
            for i, r in enumerate(rows):
                a[i, :] = r
            return a

        return Result(None, spins=c["spins"], freq_hz=c["freq_hz"], growth=c["growth"],
                      weight=c["weight"], whirl=words(c["whirl"]), label=words(c["label"]))

    def instability(self, from_: Optional[float] = None, to: Optional[float] = None,
                    step: Optional[float] = None, *, undamped: bool = False,
                    strict: bool = False) -> Result:
        """The instability regions over a spin range (``rotor instability``):
        ``regions``, a list of dicts with ``from_hz``, ``to_hz``, their
        uncertainties ``from_err_hz``, ``to_err_hz``, ``max_growth``,
        ``kind``, ``whirl``, ...; and ``method``, ``failures``."""
        j = self._json("instability", from_=from_, to=to, step=step, undamped=undamped,
                       strict=strict)
        return Result(j, regions=_rows(j["regions"]), method=j["method"],
                      damping=j["damping"], unresolved=j["unresolved"],
                      failures=j["failures"])

    def cmrr(self, common: str, differential: str, output: str, *,
             from_: Optional[float] = None, to: Optional[float] = None,
             points: Optional[int] = None, spins: Optional[Iterable[float]] = None,
             signal: Optional[str] = None, f_lab: Optional[float] = None,
             f_rot: Optional[float] = None, strict: bool = False) -> Result:
        """The common-mode rejection against spin (``rotor cmrr``): ``spins``,
        ``cmrr`` arrays, the complex responses ``common`` and ``differential``
        (spins × components), and ``minima`` (the spins of the CMRR's local
        minima, Hz)."""
        j = self._json("cmrr", common=common, differential=differential, output=output,
                       from_=from_, to=to, points=points,
                       spins=None if spins is None else np.asarray(spins, dtype=float),
                       signal=signal, f_lab=f_lab, f_rot=f_rot, strict=strict)
        pts = j["points"]
        return Result(j, spins=np.asarray(pts["spin_hz"]), cmrr=np.asarray(pts["cmrr"], dtype=float),
                      common=_complex(pts["common"]), differential=_complex(pts["differential"]),
                      minima=np.asarray(j["minima"], dtype=float))

    def selfcenter(self, from_: float = 0.0, to: float = 10.0, points: int = 400, *,
                   strict: bool = False) -> Result:
        """Each reported centre of mass's distance from the spin axis at
        equilibrium over a spin sweep (``rotor selfcenter``): ``spins`` and
        ``columns`` (the CSV's columns by name)."""
        out = self._files("selfcenter", {"--csv": "selfcenter.csv"}, plot="none",
                          from_=from_, to=to, points=points, strict=strict)
        cols = out["--csv"]
        return Result(None, spins=np.asarray(cols["nu_s"]), columns=cols)

    def simulate(self, spin: float, duration: float, *, dt: Optional[float] = None,
                 offset: Any = None, at: Any = None, impulse: Any = None, force: Any = None,
                 inertial_force: Any = None) -> Result:
        """The linear time response at spin ν_s (``rotor simulate``, exact
        propagator): ``t`` and ``columns`` (the CSV's columns by name).
        ``offset``, ``at``, ``impulse``, ``force`` are dicts (``{"x": 0}``) or
        lists of ``"NAME=VALUE"``; ``inertial_force`` as ``"F_x,F_y=1e3"``."""
        out = self._files("simulate", {"--csv": "simulate.csv"}, plot="none", spin=spin,
                          duration=duration, dt=dt, offset=offset, at=at, impulse=impulse,
                          force=force, inertial_force=inertial_force)
        cols = out["--csv"]
        return Result(None, t=np.asarray(cols["t"]), columns=cols)

    def scan(self, grid: Any, analysis: str = "modes", *, as_frame: Optional[bool] = None,
             **opts: Any) -> Any:
        """A parameter study (``rotor scan``): ``grid`` as ``{"Lambda": "1:4:31"}``
        or ``["Lambda=1:4:31", ...]`` (``--grid``), ``analysis`` one of the
        command's (modes, zero-spin, instability, cmrr, selfcenter); further
        options as keywords (``spin``, ``from_``, ``to``, ``step``, ``common``,
        ``jobs``, ``log``, ...). Returns the CSV's columns: a pandas DataFrame
        when pandas is installed (``as_frame=False`` for a dict of arrays)."""
        out = self._files("scan", {"--csv": "scan.csv"}, grid=grid, analysis=analysis, **opts)
        cols = out["--csv"]
        if as_frame is not False:
            try:
                import pandas
            except ImportError:
                if as_frame:
                    raise
            else:
                return pandas.DataFrame(cols)
        return cols


def symbolic(model: "Model | str", what: str, *, at: Any = None, at_rest: bool = False,
             expand: bool = False) -> Symbolic:
    """A derived quantity in closed form (``rotor symbolic``): ``what`` one of
    L, T, U, residual, M, A2, C2, A1, B1, B, C. ``at`` substitutes values
    (``{"eps": 0}``), ``at_rest`` the rest state, ``expand`` multiplies out.
    The result shows as LaTeX in a notebook (``latex``); ``entries`` (rows of
    strings) and ``definitions`` are in the model-file syntax, ``text`` is
    what the command prints."""
    m = Model(model) if isinstance(model, str) else model
    args = [*m._model_args(), *_options(dict(what=what, at=at, at_rest=at_rest, expand=expand))]
    j = json.loads(_rotor.symbolic_text([*args, "--json"]))
    text = _rotor.symbolic_text(args)
    tex = _rotor.symbolic_text([*args, "--format", "latex"])
    return Symbolic(j, model=j["model"], what=j["what"], rows=list(j["rows"]),
                    columns=list(j["columns"]), entries=j["entries"],
                    definitions=dict(j.get("definitions") or {}),
                    latex=_latex_display(tex), text=text)


def _latex_display(tex: str) -> str:
    """The command's LaTeX (comment lines, then the equation, then
    ``% where`` and one definition a line) as one display: the equation
    and its definitions stacked."""
    lines = tex.splitlines()
    main: list[str] = []
    defs: list[str] = []
    target = main
    for line in lines:
        if line.strip() == "% where":
            target = defs
        elif line.strip() and not line.lstrip().startswith("%"):
            target.append(line)
    parts = ["\n".join(main), *defs]
    if len(parts) == 1:
        return parts[0]
    return "\\begin{gathered}" + " \\\\ ".join(parts) + "\\end{gathered}"
