"""Checks of published releases (``graspdata check``), one runner for every release kind.

``check_release(path)`` runs every check of the release's kind and returns a
``CheckReport`` whose problems each name the file and, where it applies, the object or
grasp. A kind's content checks live beside its build step (see
:mod:`graspdata.release.kinds`).
"""

from graspdata.checks.report import CheckReport, Problem
from graspdata.checks.runner import check_release, kind_checks

__all__ = ["CheckReport", "Problem", "check_release", "kind_checks"]
