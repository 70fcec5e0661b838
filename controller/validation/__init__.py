"""Validation: measured runs of a real machine (MTConnect logs) -> comparison with vcnc -> calibration.

Input: an NC program (path or :class:`~controller.nc.NcProgram`), the machine's MTConnect SHDR
logs of runs of that program (``timestamp|item|value`` lines) and a machine model.  Output: the
measured runs (:class:`~controller.validation.shdr.MeasuredRun`: total time, time per NC line,
override history, feed samples), the program with the log's overrides replayed (an
``NcProgram``), the comparison of measured and predicted times (``Validation``: total, per
category, per block; ``validation.json``), its figures, and fitted machine keys
(``Calibration``, a machine TOML).

It runs :func:`controller.simulate.simulate` and reads the stages' outputs, so it may import
every stage and :mod:`controller.simulate`; it must not import :mod:`controller.cli` or
:mod:`controller.study`, and nothing imports it except :mod:`controller.cli`.  Only ``figures``
imports matplotlib.  Nothing is re-exported: import the module you need.

Modules:

    shdr        SHDR text -> ShdrLog (observations per item) -> MeasuredRun per ACTIVE ... PROGRAM_COMPLETED
    replay      MeasuredRun + NcProgram -> per-block override factors -> the NcProgram with them applied
    lines       what each NC line is (tool change, spindle wait, dwell, rapid, feed, other); set-point rows
                -> predicted seconds per NC line
    compare     program + logs + machine -> simulations -> Validation (validation.json)
    figures     Validation -> Figures (cumulative time along the program, feed over time)
    calibrate   programs + logs + base machine + keys -> least-squares fit -> Calibration, machine TOML text
"""
