"""Machine models: TOML files -> frozen dataclasses (the machine data every stage reads).

``load_machine("kx10")`` reads the shipped ``machine_models/kx10.toml``;
``load_machine(path, ["axes.x.max_accel_mm_s2=2500"])`` reads any file with overrides.
Input: TOML text and ``--set`` strings; output: :class:`MachineModel`.  It must not import any
stage of ``controller`` (only ``controller.errors`` and ``controller.units``); the drive
dynamics that use these values are ``controller.drives``.

Modules: ``model`` (the dataclasses, ``load_machine``, overrides), ``table`` (the strict
:class:`Table` reader, ``dump_toml``, ``did_you_mean``); ``kx10.toml`` is the shipped machine.
"""

from machine_models.model import (
    AXIS_NAMES,
    RAPID_MODES,
    WORK_OFFSET_NAMES,
    AxesLimits,
    AxisLimits,
    ControllerParams,
    CycleTimes,
    DriveParams,
    Drives,
    MachineModel,
    Setup,
    kv_from_m_min_per_mm,
    kv_to_m_min_per_mm,
    list_machines,
    load_machine,
    machine_from_dict,
    parse_override,
)
from machine_models.table import Table, dump_toml

__all__ = [
    "AXIS_NAMES",
    "RAPID_MODES",
    "WORK_OFFSET_NAMES",
    "AxesLimits",
    "AxisLimits",
    "ControllerParams",
    "CycleTimes",
    "DriveParams",
    "Drives",
    "MachineModel",
    "Setup",
    "Table",
    "dump_toml",
    "kv_from_m_min_per_mm",
    "kv_to_m_min_per_mm",
    "list_machines",
    "load_machine",
    "machine_from_dict",
    "parse_override",
]
