"""Parameter studies: designs of experiments over a model's parameters, evaluated in chunks, resumable.

* :mod:`~trackopt.study.definition` — the study file → :class:`Study`;
* :mod:`~trackopt.study.doe` — grid, Latin hypercube and Sobol designs;
* :mod:`~trackopt.study.outputs` — what a design records, and :func:`evaluate_fn`, the pure function of
  one design (on :func:`trackopt.response.response_summary`);
* :mod:`~trackopt.study.runner` — :func:`run`, chunk by chunk over every device;
* :mod:`~trackopt.study.store` — the files of a study folder, :class:`Results`, :func:`load_results`;
* :mod:`~trackopt.study.devices` — per-device dispatch of a chunk;
* :mod:`~trackopt.study.validity` — the config's physical rules on axes and designs (the ``status`` column);
* :mod:`~trackopt.study.limits` — the caps on a study's sizes and the memory estimate of a chunk;
* :mod:`~trackopt.study.sensitivity` — elasticities ∂ln y/∂ln p by autodiff.

``python -m trackopt.study STUDY.yaml`` is the CLI (:mod:`trackopt.study.__main__`).
"""

from .definition import Study, load_study, study_from_dict
from .doe import Axis, Design
from .outputs import OUTPUTS, Evaluator, check_outputs, evaluate_fn
from .runner import Interrupted, run
from .sensitivity import Elasticities, elasticities, study_elasticities
from .store import Results, load_results

__all__ = [
    "Study",
    "load_study",
    "study_from_dict",
    "Axis",
    "Design",
    "OUTPUTS",
    "Evaluator",
    "evaluate_fn",
    "check_outputs",
    "run",
    "Interrupted",
    "Results",
    "load_results",
    "Elasticities",
    "elasticities",
    "study_elasticities",
]
