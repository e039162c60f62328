"""What the page runs, without the page: its experiments, their parameters, and a loaded system per experiment.

A `Session` is the server's side of ``quadcosim app``.  It knows the experiments (the shipped five, and the
SSVs and archives given on the command line), each one's parameters with their declarations (unit, range,
description) and published values, and turns the page's values into a run: the values that differ from the
published ones become overrides, exactly those that ``quadcosim run … --set`` would set (`command_line`).
A run goes to a `LoadedSystem` kept per experiment and reset between runs, so that a change costs the loop
alone; its result is kept for the downloads and the signal plots that follow it.
"""

from __future__ import annotations

import shlex
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from ...fmus import PLANTS
from .. import catalogue
from ..builds import ensure_built
from ..describe import describe
from ..engine import names
from ..engine.errors import ConfigurationError, SimulationError, UserError
from ..engine.loading import load
from ..engine.options import RunOptions
from ..engine.result import Result
from ..engine.simulation import LoadedSystem
from ..engine.structure import ParameterSet, SystemStructure, write_ssv
from ..experiments import title_of

#: The page's own settings beside the FMUs' parameters: the step, the vehicle and the noise switch.
STEP, VEHICLE, NOISE = "run.step_size", "run.vehicle", "run.noise"
#: What the noise switch sets to 0 when it is off (a variance of 0 is no noise: the plant's declarations).
NOISE_VARIANCES = ("plant.noise_variance_position", "plant.noise_variance_attitude")
#: How many results are kept for the downloads and signal plots of the last runs.
KEPT_RESULTS = 8


@dataclass(frozen=True)
class Parameter:
    """One value the page sets: a model description's parameter, or one of the page's own settings."""

    name: str
    type: str  # "Real", "Integer", "Boolean" or "String"
    published: float | int | bool | str
    unit: str = ""
    description: str = ""
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Experiment:
    """An experiment of the page: ``parameter_set`` (a name or an SSV) run in ``system``, or in the build of the
    vehicle chosen when ``system`` is None."""

    name: str
    title: str
    parameter_set: str
    system: Path | None = None


@dataclass
class Run:
    """A run's outcome: its result (what was computed, if it stopped early) and a one-line message if it did."""

    result: Result | None
    message: str = ""
    label: str = "published"
    command: str = ""


@dataclass
class Session:
    """The experiments of a page and the systems that run them.

    ``native``: run the native FMUs (else the pythonfmu ones).  ``systems``: a user's SSVs (run in the shipped
    system) and archives or SSDs (each of their experiments, and the one their SSD binds).
    """

    native: bool
    systems: Sequence[Path] = ()
    experiments: dict[str, Experiment] = field(init=False)

    def __post_init__(self) -> None:
        self.experiments = {name: Experiment(name, title_of(name), name) for name in catalogue.names()}
        for path in map(Path, self.systems):
            if path.suffix == ".ssv":
                self._add(Experiment(path.stem, title_of(path), str(path)))
                continue
            with load(path, running=False) as loaded:
                named = list(loaded.experiments())
            if not named:
                raise ConfigurationError(f"{path} has no experiment: bind a parameter set in its SSD, or put an SSV "
                                         "beside it")
            for name in named:
                self._add(Experiment(f"{path.stem}: {name}", f"{path.name}, experiment {name}", name, path))
        self._lock = threading.Lock()
        self._built: dict[str, Path] = {}
        self._loaded: dict[tuple[Path, str | None], LoadedSystem] = {}
        self._described: dict[Path, dict[str, dict[str, object]]] = {}
        self._parameters: dict[tuple[str, str], dict[str, Parameter]] = {}
        self._results: OrderedDict[tuple, Run] = OrderedDict()

    def _add(self, experiment: Experiment) -> None:
        if experiment.name in self.experiments:
            raise ConfigurationError(f"two experiments of the app are named {experiment.name!r}: rename a file")
        self.experiments[experiment.name] = experiment

    def experiment(self, name: str) -> Experiment:
        if name not in self.experiments:
            raise ConfigurationError(f"unknown experiment {name!r}; the experiments are {', '.join(self.experiments)}")
        return self.experiments[name]

    # -- what an experiment offers ---------------------------------------------------------

    def system_of(self, experiment: Experiment, vehicle: str = "linear") -> Path:
        """The archive or SSD ``experiment`` runs in: its own, or the build of ``vehicle`` (found or built once a
        session, not at every run: `ensure_built` hashes the sources to tell)."""
        if experiment.system is not None:
            return experiment.system
        if vehicle not in self._built:
            self._built[vehicle] = Path(ensure_built(plant=vehicle, native=self.native, progress=False))
        return self._built[vehicle]

    def components(self, experiment: Experiment, vehicle: str = "linear") -> dict[str, dict[str, object]]:
        """`describe` of the experiment's system: every component's variables, as declared (read once)."""
        system = self.system_of(experiment, vehicle)
        if system not in self._described:
            self._described[system] = describe(system)
        return self._described[system]

    def structure(self, experiment: Experiment, vehicle: str = "linear") -> tuple[SystemStructure,
                                                                                    ParameterSet | None]:
        """The experiment's system structure and its parameter set, in one reading of its SSD."""
        with load(self.system_of(experiment, vehicle), experiment.parameter_set, running=False) as loaded:
            return loaded.structure, loaded.parameter_set

    def parameters(self, experiment: Experiment, vehicle: str = "linear") -> dict[str, Parameter]:
        """Every parameter of the experiment's system with its published value (the parameter set's, else the
        declared start), and the page's own settings (`STEP`, `VEHICLE`, `NOISE`); read once."""
        if (experiment.name, vehicle) not in self._parameters:
            self._parameters[experiment.name, vehicle] = self._read_parameters(experiment, vehicle)
        return self._parameters[experiment.name, vehicle]

    def _read_parameters(self, experiment: Experiment, vehicle: str) -> dict[str, Parameter]:
        structure, pset = self.structure(experiment, vehicle)
        published = pset.values if pset else {}
        found = {}
        for component, described in self.components(experiment, vehicle).items():
            for v in described["variables"]:
                if v["causality"] != "parameter" or v["type"] not in ("Real", "Integer", "Boolean"):
                    continue
                name = f"{component}.{v['name']}"
                value = published.get(name, v["start"])
                found[name] = Parameter(name, v["type"], _typed(name, value, v["type"]), v["unit"] or "",
                                        v["description"] or "", v["min"], v["max"])
        found[STEP] = Parameter(STEP, "Real", structure.step_size, "s", "Communication step h of the co-simulation",
                                0.0)
        found[VEHICLE] = Parameter(VEHICLE, "String", "linear", "", "The vehicle: the linear near-hover model or "
                                   "the nonlinear rigid body")
        if all(name in found for name in NOISE_VARIANCES):
            noisy = any(found[name].published for name in NOISE_VARIANCES)
            found[NOISE] = Parameter(NOISE, "Boolean", noisy, "", "Measurement noise on (off: both variances 0)")
        return found

    # -- a run -------------------------------------------------------------------------------

    def overrides(self, experiment: Experiment, values: Mapping[str, object]) -> tuple[dict[str, object], str,
                                                                                         float | None]:
        """The FMU parameters that ``values`` change from the published ones, the vehicle and the step (None:
        the system's)."""
        vehicle = str(values.get(VEHICLE, "linear")) if experiment.system is None else "linear"
        if vehicle not in PLANTS:
            raise ConfigurationError(f"unknown vehicle {vehicle!r}; the vehicles are {', '.join(PLANTS)}")
        parameters = self.parameters(experiment, vehicle)
        checked = {}
        for name, value in values.items():
            if name not in parameters:
                raise ConfigurationError(f"unknown parameter {name!r} of experiment {experiment.name!r}")
            if value is None or value == "":
                raise ConfigurationError(f"{name}: enter a value")
            checked[name] = _typed(name, value, parameters[name].type)
        changed = {name: value for name, value in checked.items() if "." in name and not name.startswith("run.")
                   and value != parameters[name].published}
        if NOISE in checked and not checked[NOISE] and parameters[NOISE].published:
            changed.update({name: 0.0 for name in NOISE_VARIANCES})
        step = checked.get(STEP, parameters[STEP].published)
        return changed, vehicle, (None if step == parameters[STEP].published else step)

    def current_values(self, experiment: Experiment, values: Mapping[str, object]) -> dict[str, object]:
        """Every FMU parameter's value in the run of ``values``: the published ones, and what the page changed."""
        try:
            overrides, vehicle, _ = self.overrides(experiment, values)
        except UserError:
            overrides, vehicle = {}, "linear"
        return {**{n: p.published for n, p in self.parameters(experiment, vehicle).items()}, **overrides}

    def run(self, name: str, values: Mapping[str, object]) -> Run:
        """Run experiment ``name`` with the page's ``values``; a refused or failed run is a `Run` with its message
        (and what it computed), never an exception."""
        try:
            experiment = self.experiment(name)
            overrides, vehicle, step = self.overrides(experiment, values)
        except UserError as error:
            return Run(None, str(error))
        key = (name, vehicle, step, tuple(sorted(overrides.items())))
        with self._lock:
            if key in self._results:
                self._results.move_to_end(key)
                return self._results[key]
            outcome = Run(None, label=_label(overrides, vehicle, step),
                          command=self.command_line(experiment, overrides, vehicle, step))
            system = self.system_of(experiment, vehicle)
            try:
                loaded = self._loaded.get((system, experiment.parameter_set))
                if loaded is None:
                    loaded = LoadedSystem(system, experiment.parameter_set, log=lambda *message: None)
                    self._loaded[(system, experiment.parameter_set)] = loaded
                outcome.result = loaded.run(RunOptions(step_size=step, progress=False), overrides)
            except Exception as error:  # a run that fails is a message on the page, whatever failed
                self._forget(system, experiment.parameter_set)
                outcome.result = error.result if isinstance(error, SimulationError) else None
                outcome.message = str(error) if isinstance(error, UserError) else f"{type(error).__name__}: {error}"
            self._results[key] = outcome
            while len(self._results) > KEPT_RESULTS:
                self._results.popitem(last=False)
            return outcome

    def _forget(self, system: Path, parameter_set: str | None) -> None:
        """Close a system whose run failed: an FMU that failed may not reset, so the next run loads it anew."""
        loaded = self._loaded.pop((system, parameter_set), None)
        if loaded is not None:
            loaded.close()

    def close(self) -> None:
        with self._lock:
            for key in list(self._loaded):
                self._forget(*key)

    # -- taking a run away -------------------------------------------------------------------

    def command_line(self, experiment: Experiment, overrides: Mapping[str, object], vehicle: str,
                     step: float | None) -> str:
        """The ``quadcosim run`` command that reproduces a run of the page."""
        words = ["quadcosim", "run", experiment.parameter_set]
        if experiment.system is not None:
            words += ["--system", str(experiment.system)]
        else:
            words += ["--native"] if self.native else []
            words += [f"--plant={vehicle}"] if vehicle != "linear" else []
        words += [f"--step={step!r}"] if step is not None else []
        for name, value in overrides.items():
            words.append(f"--set={name}={_text(value)}")
        return shlex.join(words)

    def ssv(self, name: str, values: Mapping[str, object], out: Path) -> Path:
        """The page's setting as an SSV that ``quadcosim run`` runs unchanged: the experiment's values with the
        page's changes, and its stop time.  (The step and the vehicle are the command line's: an SSV holds
        parameter values.)"""
        experiment = self.experiment(name)
        overrides, vehicle, _ = self.overrides(experiment, values)
        structure, pset = self.structure(experiment, vehicle)
        stop = pset.stop_time if pset and pset.stop_time is not None else structure.stop_time
        base = pset or ParameterSet(name, "")
        changed = ", ".join(f"{k}={_text(v)}" for k, v in overrides.items()) or "nothing"
        return write_ssv(replace(base, name=f"{Path(base.name).stem}-app", values={**base.values, **overrides},
                                 description=f"{experiment.title}; changed in quadcosim app: {changed}",
                                 stop_time=stop), out)


def _typed(name: str, value: object, kind: str) -> float | int | bool | str:
    """A page's value (a number, a checklist's list, the vehicle's name) as the parameter's type: an FMI type's
    as ``--set`` converts it (`names.convert`)."""
    return str(value) if kind == "String" else names.convert(name, kind, value)


def _text(value: object) -> str:
    """A value as ``--set`` reads it."""
    return ("true" if value else "false") if isinstance(value, bool) else repr(value)


def _label(overrides: Mapping[str, object], vehicle: str, step: float | None) -> str:
    """A run's name in a legend: what it changed, or "published"."""
    listed = [f"{k.split('.', 1)[1]}={_text(v)}" for k, v in overrides.items()]
    listed += [f"step={step!r}"] if step is not None else []
    listed += [vehicle] if vehicle != "linear" else []
    return ", ".join(listed) or "published"
