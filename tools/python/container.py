"""ClosedLoopChassis.fmu: ForestryChassis and LevelingController in one FMU, with fmpy's FMU
container (fmpy 0.3.32: `fmpy.container_fmu`, the successor of `fmpy.fmucontainer`).

The two FMUs are wired by name exactly as in closed_loop.py (every controller input is named after
the chassis output it reads, every cylinder-velocity output after the chassis input it drives).
The container exposes:

* parameters `legs.mode` (start 1 = external, so that the chassis listens to the controller),
  `obstacle.x` and `scanner.range` (each set in both FMUs: the chassis' terrain and scanner, the
  controller's preview), `preview.enabled` and `preview.source` (0 the chassis' scanner, whose
  32 heights are connected by name like every other input; 1 the obstacle's parameters);
* the input `drive.speed` (to the chassis);
* outputs: the chassis' attitude, heights and distance, and the controller's commands.

How the container steps (measured against closed_loop.py, identical to the last bit): each
`fmi2DoStep` steps the chassis, then the controller, then passes the connections in their listed
order (chassis -> controller first, then controller -> chassis). Nothing is passed before the first
step. closed_loop.py follows the same order.

Two workarounds for fmpy 0.3.32, both checked by tests/python/test_closed_loop.py:
* a connection's type is written unmapped ("Real"), which the container rejects: the connectors
  are given the container's type names (Float64, Int32);
* the container numbers its variables from 1 (value reference 0 is reserved), while
  `create_container_fmu` writes them from 0: the value references of modelDescription.xml are
  shifted by one after packaging.

Usage:  python tools/python/container.py [--out target/fmu/ClosedLoopChassis.fmu]
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

import attrs
from fmpy import read_model_description
from fmpy.container_fmu import Configuration
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Connection
from fmpy.model_description import (CoSimulation, DefaultExperiment, ModelDescription,
                                    ModelVariable, Unknown)
from lxml import etree

import closed_loop

STEP = closed_loop.STEP
CHASSIS_OUTPUTS = ["joint.pitch", "joint.roll", "rearFrame.pitch", "rearFrame.roll", "rearFrame.z",
                   "frontFrame.z", "distance", "speed"]
CONTAINER_TYPES = {"Real": "Float64", "Integer": "Int32"}


def _typed(variable: ModelVariable) -> ModelVariable:
    """The connector with the container's type name (see the module docstring)."""
    return attrs.evolve(variable, type=CONTAINER_TYPES.get(variable.type, variable.type))


def configuration(directory: Path) -> Configuration:
    """The container's configuration for the FMUs in `directory`."""
    components = []
    for name, filename in (("chassis", "ForestryChassis.fmu"), ("controller", "LevelingController.fmu")):
        path = directory / filename
        components.append(Component(name=name, filename=path,
                                    modelDescription=read_model_description(str(path))))
    chassis, controller = components
    chassis_vars = {v.name: v for v in chassis.modelDescription.modelVariables}
    controller_vars = {v.name: v for v in controller.modelDescription.modelVariables}
    to_controller, to_chassis = [], []
    for v in controller.modelDescription.modelVariables:
        partner = chassis_vars.get(v.name)
        if v.causality == "input":
            to_controller.append(Connection(startElement=chassis, startConnectors=[_typed(partner)],
                                            endElement=controller, endConnectors=[_typed(v)]))
        elif v.causality == "output" and partner is not None and partner.causality == "input":
            to_chassis.append(Connection(startElement=controller, startConnectors=[_typed(v)],
                                         endElement=chassis, endConnectors=[_typed(partner)]))
    variables, mappings = [], {}

    def expose(name, causality, variability, type_, targets, start=None):
        variable = ModelVariable(name=name, type=type_, causality=causality,
                                 variability=variability, start=start,
                                 description=targets[0][1].description)
        variables.append(variable)
        mappings[variable] = targets

    expose("legs.mode", "parameter", "fixed", "Integer", [(chassis, chassis_vars["legs.mode"])], "1")
    expose("obstacle.x", "parameter", "fixed", "Real",
           [(chassis, chassis_vars["obstacle.x"]), (controller, controller_vars["obstacle.x"])],
           chassis_vars["obstacle.x"].start)
    expose("preview.enabled", "parameter", "fixed", "Boolean",
           [(controller, controller_vars["preview.enabled"])], "false")
    expose("preview.source", "parameter", "fixed", "Integer",
           [(controller, controller_vars["preview.source"])], "0")
    expose("scanner.range", "parameter", "fixed", "Real",
           [(chassis, chassis_vars["scanner.range"]), (controller, controller_vars["scanner.range"])],
           chassis_vars["scanner.range"].start)
    expose("drive.speed", "input", "continuous", "Real", [(chassis, chassis_vars["drive.speed"])],
           chassis_vars["drive.speed"].start)
    for name in CHASSIS_OUTPUTS:
        expose(name, "output", "continuous", "Real", [(chassis, chassis_vars[name])])
    for connection in to_chassis:
        name = connection.startConnectors[0].name
        expose(name, "output", "continuous", "Real", [(controller, controller_vars[name])])
    token = uuid.UUID(bytes=hashlib.sha256(
        "".join(c.modelDescription.guid for c in components).encode()).digest()[:16])
    description = ModelDescription(
        fmiVersion="2.0",
        modelName="ClosedLoopChassis",
        instantiationToken="{" + str(token) + "}",
        description="ForestryChassis (legs.mode = 1) closed with LevelingController",
        generationTool="tools/python/container.py (fmpy.container_fmu)",
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=STEP,
                                  canHandleVariableCommunicationStepSize=True),
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=str(closed_loop.STOP),
                                            stepSize=str(STEP)),
        modelVariables=variables,
    )
    outputs = [Unknown(variable=v) for v in variables if v.causality == "output"]
    description.outputs = outputs
    description.initialUnknowns = list(outputs)
    return Configuration(parallelDoStep=False, modelDescription=description,
                         components=components, connections=to_controller + to_chassis,
                         variableMappings=mappings)


def _shift_value_references(archive: Path) -> None:
    """Renumbers modelDescription.xml's value references from 1 (see the module docstring)."""
    shifted = archive.with_suffix(".tmp")
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(shifted, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = etree.fromstring(data)
                for variable in root.iter("ScalarVariable"):
                    variable.set("valueReference", str(int(variable.get("valueReference")) + 1))
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
            target.writestr(item, data)
    shifted.replace(archive)


def build(directory: Path | None = None, output: Path | None = None) -> Path:
    """Writes ClosedLoopChassis.fmu (default: next to the FMUs) and returns its path."""
    directory = directory or closed_loop.fmu_dir()
    output = output or directory / "ClosedLoopChassis.fmu"
    work = Path(tempfile.mkdtemp(prefix="closed-loop-container-"))
    try:
        (work / "unzipped").mkdir()
        if output.exists():
            output.unlink()
        create_container_fmu(configuration(directory), work / "unzipped", output)
        _shift_value_references(output)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmus", type=Path, help="folder with the two FMUs [target/fmu]")
    parser.add_argument("--out", type=Path, help="the container [<fmus>/ClosedLoopChassis.fmu]")
    args = parser.parse_args()
    print(build(args.fmus, args.out))


if __name__ == "__main__":
    main()
