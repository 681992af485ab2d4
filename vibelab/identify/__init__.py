"""From runs to limits: what the stepper drive can do, and its tuned PPF configuration.

One module per question (thesis sections 3.3, 4.2.2-4.2.3, 5.2-5.3):

* :mod:`~vibelab.identify.limits` -- loss of synchronism on a ramp (max velocity), survival
  of a one-step jump (max acceleration), the max-jump curve;
* :mod:`~vibelab.identify.ppf` -- :class:`PpfConfig`, ``ppf_<system>.toml`` and its C
  header, the MIPPF (ppf_tuning) runs;
* :mod:`~vibelab.identify.run` -- :func:`analyse_file` / :func:`analyse_run`, one run,
  whose numbers are the experiment's typed :class:`RunResult` (:func:`result_type`);
* :mod:`~vibelab.identify.system` -- :func:`summarise_system`, one system's runs.
"""

# every analyser's module, so that each experiment's result type is declared whatever
# a caller imported first (RunAnalysis types a result by the declared types)
from . import limits, motor, step_response, sweep, validation  # noqa: F401
from ._base import RunAnalysis, RunResult
from .ppf import PpfConfig, load_ppf, write_ppf
from .run import EXPERIMENTS, analyse_file, analyse_run, result_type, result_types
from .system import SystemSummary, summarise_system

__all__ = ["EXPERIMENTS", "PpfConfig", "RunAnalysis", "RunResult", "SystemSummary",
           "analyse_file", "analyse_run", "load_ppf", "result_type", "result_types",
           "summarise_system", "write_ppf"]
