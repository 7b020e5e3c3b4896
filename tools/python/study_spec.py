"""A design study's file (TOML, or YAML) read and expanded into its runs (tools/python/study.py).

A study file names (docs/studies.md has the full reference; tools/studies/ the examples):

    name = "paper-question"
    stop_time = 15.0                 # s, or an expression of the run's values (rounded up to a step)
    step = 0.0075                    # s, the communication step
    metrics = ["joint.peakPitch", "crossed"]      # study_metrics.METRICS; default: DEFAULT_METRICS
    coupling = "chassis"             # or "closed-loop" (chassis + LevelingController wired by name)

    [fmus]                           # optional; default target/fmu/<name>.fmu ($FMU_DIR honoured)
    chassis = "path/ForestryChassis.fmu"      # relative to the study file
    controller = "path/LevelingController.fmu"

    [fixed]                          # start values of every run ("controller:NAME" for the controller)
    "legs.clock" = "distance"        # enumeration items by name, true/false for Booleans

    [linked]                         # derived from the others, in this order
    "obstacle.x" = "3.8 * drive.speed + 0.0478"

    [configurations.closedLoop]      # optional named set-ups, varied as the column `configuration`
    coupling = "closed-loop"
    values = { "legs.mode" = "external" }

    [grid]                           # full factorial: a list, or {from, to, num}
    "drive.speed" = { from = 0.2, to = 2.0, num = 10 }

    [sample]                         # seeded Latin hypercube ("lhs") or Monte Carlo ("montecarlo")
    method = "lhs"
    size = 100
    seed = 1
    [sample.variables]
    "tyre.friction" = { min = 0.25, max = 0.35 }         # uniform
    "obstacle.shape" = { items = ["trapezoid", "box"] }  # one of, equally likely

    [sensitivity]                    # SALib: "sobol" (Saltelli sampling) or "morris"
    method = "sobol"
    size = 1024                      # Saltelli's N (N·(D+2) runs) or Morris' trajectories
    [sensitivity.variables]
    "tyre.friction" = { min = 0.25, max = 0.35 }

Runs are the grid × the sample (either may be absent), or the sensitivity design alone. In a
closed-loop run every chassis start value whose name is also a parameter of the controller
(obstacle.*, tyre.radius, legs.neutral.*) is given to the controller too: its terrain preview
sees the same obstacle as the chassis ("linked by name").
"""

from __future__ import annotations

import ast
import difflib
import hashlib
import itertools
import json
import math
import operator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description

import closed_loop
import study_metrics

CONTROLLER_PREFIX = "controller:"
COUPLINGS = ("chassis", "closed-loop")
FMU_FILES = {"chassis": "ForestryChassis.fmu", "controller": "LevelingController.fmu"}
EXTERNAL_LEGS = 1  # legs.mode = external: the chassis follows its cylinder-velocity inputs


class StudyError(ValueError):
    """A study file that cannot be run, with the reason."""


def load_file(path: Path) -> dict:
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml  # PyYAML: only for YAML study files

        return yaml.safe_load(text) or {}
    import tomllib  # Python 3.11+

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{path}: {error}") from error


# ------------------------------------------------------------------ expressions
_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
              ast.UAdd: operator.pos}
_FUNCTIONS = {"min": min, "max": max, "abs": abs, "sqrt": math.sqrt, "sin": math.sin,
              "cos": math.cos, "tan": math.tan, "radians": math.radians, "degrees": math.degrees,
              "ceil": math.ceil, "floor": math.floor}


def _dotted(node: ast.AST) -> str | None:
    """`drive.speed`, `leg[1].liftCylinder.length`, `controller:x` is not an expression name."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        base = _dotted(node.value)
        return None if base is None else f"{base}[{node.slice.value}]"
    return None


def evaluate(expression: str, values: dict) -> float:
    """Arithmetic over the run's values by name (+ − · / **, min, max, abs, sqrt, trigonometry);
    nothing else is evaluated."""
    try:
        tree = ast.parse(expression, mode="eval")
    except SyntaxError as error:
        raise StudyError(f"expression {expression!r}: {error.msg}") from error

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](walk(node.operand))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in _FUNCTIONS and not node.keywords):
            return _FUNCTIONS[node.func.id](*[walk(a) for a in node.args])
        name = _dotted(node)
        if name is not None:
            if name not in values:
                raise StudyError(f"expression {expression!r}: no value named {name!r} "
                                 f"(known: {', '.join(sorted(values))})")
            value = values[name]
            if isinstance(value, str):
                raise StudyError(f"expression {expression!r}: {name} is {value!r}, not a number")
            return value
        raise StudyError(f"expression {expression!r}: {ast.dump(node)} is not allowed")

    return float(walk(tree))


# ------------------------------------------------------------------ variables
@dataclass
class Interface:
    """One FMU's model description: GUID, settable variables and their types."""

    path: Path
    guid: str
    variables: dict
    enumerations: dict  # type name -> {item name: value}
    units: dict  # variable name -> (unit, display unit, factor, offset)

    @classmethod
    def read(cls, path: Path) -> "Interface":
        if not path.is_file():
            raise StudyError(f"{path} does not exist (build the FMUs: cargo run --release -p tools -- build)")
        description = read_model_description(str(path))
        enumerations = {t.name: {item.name: int(item.value) for item in t.items}
                        for t in description.typeDefinitions if t.type == "Enumeration"}
        units = {}
        for v in description.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            display = v.displayUnit or (v.declaredType.displayUnit if v.declaredType is not None else None)
            factor, offset = 1.0, 0.0
            if unit and display:
                for definition in description.unitDefinitions:
                    if definition.name == unit:
                        for d in definition.displayUnits:
                            if d.name == display:
                                factor, offset = float(d.factor), float(d.offset)
            units[v.name] = (unit or "", display or unit or "", factor, offset)
        return cls(path, description.guid, {v.name: v for v in description.modelVariables},
                   enumerations, units)

    def outputs(self) -> set:
        return {n for n, v in self.variables.items() if v.causality == "output"}

    def parameter_names(self) -> set:
        return {n for n, v in self.variables.items() if v.causality == "parameter"}

    def resolve(self, name: str, value, role: str):
        """The value as the FMU takes it: float, int (enumeration items by name) or bool."""
        variable = self.variables.get(name)
        if variable is None:
            close = difflib.get_close_matches(name, self.variables, n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise StudyError(f"{role} has no variable {name!r}{hint}")
        if variable.causality not in ("parameter", "input"):
            raise StudyError(f"{role} variable {name} is a {variable.causality}: only parameters "
                             f"and inputs take start values")
        kind = variable.type
        if kind == "Real":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise StudyError(f"{name} is Real: {value!r} is not a number")
            return float(value)
        if kind == "Enumeration":
            items = self.enumerations.get(variable.declaredType.name, {})
            if isinstance(value, str):
                if value not in items:
                    raise StudyError(f"{name}: {value!r} is not one of {', '.join(items)}")
                return items[value]
            if isinstance(value, (int, float)) and float(value).is_integer() and int(value) in items.values():
                return int(value)
            raise StudyError(f"{name}: {value!r} is not one of {', '.join(items)}")
        if kind == "Integer":
            if isinstance(value, bool) or not float(value).is_integer():
                raise StudyError(f"{name} is Integer: {value!r} is not an integer")
            return int(value)
        if kind == "Boolean":
            if isinstance(value, str) and value in ("true", "false"):
                return value == "true"
            if isinstance(value, bool):
                return value
            raise StudyError(f"{name} is Boolean: {value!r} is neither true nor false")
        raise StudyError(f"{name}: type {kind} is not supported")

    def default(self, name: str):
        variable = self.variables[name]
        if variable.type == "Real":
            return float(variable.start)
        if variable.type == "Boolean":
            return variable.start in ("true", "1", True)
        return int(variable.start)


# ------------------------------------------------------------------ the study
@dataclass
class Run:
    run_id: str
    coupling: str
    stop_time: float
    step: float
    chassis: dict
    controller: dict
    columns: dict  # the row's input columns: varied (as given) and linked values
    sample_index: int
    geometry: dict = field(default_factory=dict)  # the parameters the metrics read

    def to_task(self) -> dict:
        return {"run_id": self.run_id, "coupling": self.coupling, "stop_time": self.stop_time,
                "step": self.step, "chassis": self.chassis, "controller": self.controller,
                "geometry": self.geometry}


def run_id(coupling: str, stop_time: float, step: float, chassis: dict, controller: dict) -> str:
    """A hash of everything the run's numbers depend on except the FMU binaries (whose GUIDs the
    results directory records once): the same inputs give the same id in any study."""
    canonical = json.dumps({"coupling": coupling, "stop_time": stop_time, "step": step,
                            "chassis": chassis, "controller": controller}, sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()[:24]


def whole_steps(stop_time: float, step: float) -> float:
    """The stop time rounded up to a whole number of communication steps (k·h), so that every
    master (fmpy's simulate_fmu, closed_loop.py, the study's loop) steps the same grid."""
    steps = max(1, math.ceil(stop_time / step - 1e-9))
    return steps * step


def _levels(spec, name: str) -> list:
    if isinstance(spec, list):
        if not spec:
            raise StudyError(f"grid {name}: empty list")
        return spec
    if isinstance(spec, dict) and {"from", "to", "num"} <= spec.keys():
        return [float(v) for v in np.linspace(spec["from"], spec["to"], int(spec["num"]))]
    raise StudyError(f"grid {name}: give a list or {{from, to, num}}")


def _distribution(spec, name: str):
    """(kind, data): ("range", (min, max)) or ("items", [..])."""
    if isinstance(spec, dict) and {"min", "max"} <= spec.keys():
        low, high = float(spec["min"]), float(spec["max"])
        if not high > low:
            raise StudyError(f"{name}: max must exceed min")
        return "range", (low, high)
    if isinstance(spec, dict) and ("items" in spec or "values" in spec):
        items = list(spec.get("items", spec.get("values")))
        if not items:
            raise StudyError(f"{name}: no items")
        return "items", items
    raise StudyError(f"{name}: give {{min, max}} or {{items = [...]}}")


def _map_unit(kind, data, u: float):
    if kind == "range":
        low, high = data
        return float(low + (high - low) * u)
    return data[min(int(u * len(data)), len(data) - 1)]


# The keys a study file may have (a misspelt one is refused, not ignored).
KEYS = {
    "": {"name", "description", "step", "stop_time", "metrics", "coupling", "batch", "fmus",
         "fixed", "linked", "configurations", "grid", "sample", "sensitivity", "plot"},
    "fmus": {"chassis", "controller"},
    "sample": {"method", "size", "seed", "variables"},
    "sensitivity": {"method", "size", "seed", "levels", "variables"},
    "plot": {"x", "y", "panels", "metrics", "si"},
    "configuration": {"coupling", "values"},
}


def _check_keys(data: dict) -> None:
    def check(table, allowed, where):
        if not isinstance(table, dict):
            raise StudyError(f"{where or 'the study'} must be a table")
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise StudyError(f"{where or 'the study file'}: unknown key(s) {', '.join(unknown)} "
                             f"(known: {', '.join(sorted(allowed))})")

    check(data, KEYS[""], "")
    for section in ("fmus", "sample", "sensitivity", "plot"):
        if section in data:
            check(data[section], KEYS[section], f"[{section}]")
    for name, setup in data.get("configurations", {}).items():
        check(setup, KEYS["configuration"], f"[configurations.{name}]")


class Study:
    def __init__(self, data: dict, path: Path | None = None, fmu_directory: Path | None = None):
        _check_keys(data)
        self.data = data
        self.path = path
        self.name = str(data.get("name", path.stem if path else "study"))
        base = path.parent if path else Path.cwd()
        self.step = float(data.get("step", closed_loop.STEP))
        if not self.step > 0.0:
            raise StudyError("step must be positive")
        self.stop_time = data.get("stop_time", closed_loop.STOP)
        self.batch = data.get("batch")
        self.configurations = data.get("configurations", {})
        self.coupling = data.get("coupling", "chassis")
        couplings = {self.coupling} | {c.get("coupling", self.coupling) for c in self.configurations.values()}
        for c in couplings:
            if c not in COUPLINGS:
                raise StudyError(f"coupling {c!r} is none of {', '.join(COUPLINGS)}")
        directory = fmu_directory or closed_loop.fmu_dir()
        fmus = data.get("fmus", {})
        self.interfaces = {"chassis": Interface.read(self._fmu_path(fmus, "chassis", base, directory))}
        if "closed-loop" in couplings:
            self.interfaces["controller"] = Interface.read(
                self._fmu_path(fmus, "controller", base, directory))
        chassis_outputs = self.interfaces["chassis"].outputs()
        self.metrics, self.absent_metrics = study_metrics.available(
            list(data.get("metrics", study_metrics.DEFAULT_METRICS)), chassis_outputs)
        self.outputs = study_metrics.outputs_for(self.metrics)
        self.fixed = dict(data.get("fixed", {}))
        self.linked = dict(data.get("linked", {}))
        self.grid = {n: _levels(s, n) for n, s in data.get("grid", {}).items()}
        if self.configurations and "configuration" not in self.grid:
            self.grid["configuration"] = list(self.configurations)
        for name in self.grid.get("configuration", []):
            if name not in self.configurations:
                raise StudyError(f"grid configuration {name!r} is not in [configurations]")
        self.sample = data.get("sample")
        self.sensitivity = data.get("sensitivity")
        if self.sensitivity and (self.sample or self.grid):
            raise StudyError("[sensitivity] is a design of its own: no [grid] or [sample] beside it")

    @staticmethod
    def _fmu_path(fmus: dict, role: str, base: Path, directory: Path) -> Path:
        if role in fmus:
            path = Path(fmus[role])
            return path if path.is_absolute() else (base / path).resolve()
        return directory / FMU_FILES[role]

    def guids(self) -> dict:
        return {role: i.guid for role, i in self.interfaces.items()}

    # -------------------------------------------------------------- designs
    def varied_names(self) -> list:
        names = list(self.grid)
        if self.sample:
            names += list(self.sample.get("variables", {}))
        if self.sensitivity:
            names += list(self.sensitivity.get("variables", {}))
        return names

    def sensitivity_problem(self) -> tuple[dict, list]:
        """SALib's problem and the distributions of the sensitivity variables (ranges only)."""
        variables = self.sensitivity.get("variables", {})
        if not variables:
            raise StudyError("[sensitivity.variables] is empty")
        bounds = []
        for name, spec in variables.items():
            kind, data = _distribution(spec, name)
            if kind != "range":
                raise StudyError(f"sensitivity variable {name}: give {{min, max}}")
            bounds.append(list(data))
        return {"num_vars": len(variables), "names": list(variables), "bounds": bounds}, list(variables)

    def sensitivity_matrix(self) -> np.ndarray:
        method = self.sensitivity.get("method", "sobol")
        size = int(self.sensitivity.get("size", 1024))
        seed = int(self.sensitivity.get("seed", 1))
        problem, _ = self.sensitivity_problem()
        if method == "sobol":
            from SALib.sample import sobol as sobol_sample

            return sobol_sample.sample(problem, size, calc_second_order=False, seed=seed)
        if method == "morris":
            from SALib.sample import morris as morris_sample

            return morris_sample.sample(problem, size, num_levels=int(self.sensitivity.get("levels", 4)),
                                        seed=seed)
        raise StudyError(f"sensitivity method {method!r} is neither sobol nor morris")

    def _sample_points(self) -> list:
        if not self.sample:
            return [({}, -1)]
        variables = self.sample.get("variables", {})
        if not variables:
            raise StudyError("[sample.variables] is empty")
        size = int(self.sample.get("size", 0))
        if size < 1:
            raise StudyError("[sample] size must be at least 1")
        seed = int(self.sample.get("seed", 1))
        method = self.sample.get("method", "lhs")
        dims = len(variables)
        if method == "lhs":
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=dims, seed=seed).random(size)
        elif method == "montecarlo":
            unit = np.random.default_rng(seed).random((size, dims))
        else:
            raise StudyError(f"sample method {method!r} is neither lhs nor montecarlo")
        distributions = [_distribution(s, n) for n, s in variables.items()]
        return [({name: _map_unit(kind, data, u) for (name, (kind, data)), u
                  in zip(zip(variables, distributions), row)}, index)
                for index, row in enumerate(unit)]

    def points(self) -> list:
        """Every run's varied values (as given), with its sample index."""
        if self.sensitivity:
            _, names = self.sensitivity_problem()
            return [({n: float(v) for n, v in zip(names, row)}, i)
                    for i, row in enumerate(self.sensitivity_matrix())]
        grid_names = list(self.grid)
        grid = [dict(zip(grid_names, combo)) for combo in itertools.product(*self.grid.values())]
        return [({**g, **s}, index) for g in grid for s, index in self._sample_points()]

    # -------------------------------------------------------------- runs
    def make_run(self, varied: dict, sample_index: int) -> Run:
        configuration = varied.get("configuration")
        setup = self.configurations.get(configuration, {}) if configuration else {}
        coupling = setup.get("coupling", self.coupling)
        given = {**self.fixed, **setup.get("values", {}),
                 **{n: v for n, v in varied.items() if n != "configuration"}}
        chassis_if = self.interfaces["chassis"]
        chassis, controller = {}, {}
        numbers = {}  # what expressions see: resolved numbers by name
        for name, value in given.items():
            if name.startswith(CONTROLLER_PREFIX):
                if coupling != "closed-loop":
                    continue  # a controller value in a chassis-alone configuration
                controller[name[len(CONTROLLER_PREFIX):]] = self.interfaces["controller"].resolve(
                    name[len(CONTROLLER_PREFIX):], value, "LevelingController")
                numbers[name] = controller[name[len(CONTROLLER_PREFIX):]]
            else:
                chassis[name] = chassis_if.resolve(name, value, "ForestryChassis")
                numbers[name] = chassis[name]
        columns = dict(varied)
        for name, expression in self.linked.items():
            value = evaluate(str(expression), numbers)
            if name.startswith(CONTROLLER_PREFIX):
                if coupling == "closed-loop":
                    controller[name[len(CONTROLLER_PREFIX):]] = self.interfaces["controller"].resolve(
                        name[len(CONTROLLER_PREFIX):], value, "LevelingController")
            else:
                chassis[name] = chassis_if.resolve(name, value, "ForestryChassis")
            numbers[name] = value
            columns[name] = value
        if coupling == "closed-loop":
            mode = chassis.setdefault("legs.mode", EXTERNAL_LEGS)
            if mode != EXTERNAL_LEGS:
                raise StudyError(f"a closed-loop run needs legs.mode = external, not {mode} "
                                 f"(configuration {configuration!r})")
            shared = self.interfaces["controller"].parameter_names()
            for name, value in chassis.items():
                if name in shared and name not in controller:
                    controller[name] = self.interfaces["controller"].resolve(name, value, "LevelingController")
        stop = self.stop_time
        stop = evaluate(stop, numbers) if isinstance(stop, str) else float(stop)
        if not stop > 0.0:
            raise StudyError(f"stop time {stop} is not positive")
        stop = whole_steps(stop, self.step)
        geometry = {n: chassis.get(n, chassis_if.default(n)) for n in study_metrics.GEOMETRY_PARAMETERS}
        return Run(run_id(coupling, stop, self.step, chassis, controller), coupling, stop,
                   self.step, chassis, controller, columns, sample_index, geometry)

    def runs(self) -> list:
        return [self.make_run(varied, index) for varied, index in self.points()]


def load(path: Path, fmu_directory: Path | None = None) -> Study:
    return Study(load_file(path), path, fmu_directory)
