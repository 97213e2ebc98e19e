"""Real data shipped with the package (also in a wheel): paths to the bundled records.

``emps()`` is the EMPS benchmark record (electro-mechanical positioning system; Janot,
Gautier, Brunot 2019), its source, citation and published reference model in
``frictionnet/datasets/emps/README.md``::

    from frictionnet.datasets import emps
    from frictionnet.data import prepare
    patterns = prepare(emps(), columns={"t": "t_s", "y": "qm_m", "force": "force_N"},
                       mass_kg=95.1089)

From the command line: ``frictionnet datasets path emps``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InputError

__all__ = ["DATASETS", "dataset_path", "emps"]

#: Dataset name -> (file inside this package, one-line description).
DATASETS: dict[str, tuple[str, str]] = {
    "emps": ("emps/DATA_EMPS.csv",
             "EMPS benchmark: electro-mechanical positioning system, measured, 1 kHz, "
             "24841 samples (Janot, Gautier, Brunot 2019)"),
}


def dataset_path(name: str) -> Path:
    """Path of the bundled dataset ``name`` (a key of `DATASETS`).

    Raises
    ------
    InputError
        Unknown name, or the file is missing from the installation.
    """
    if name not in DATASETS:
        raise InputError(f"dataset {name!r}: unknown (known: {', '.join(DATASETS)})")
    rel = DATASETS[name][0]
    path = Path(str(resources.files(__name__).joinpath(rel)))
    if not path.is_file():
        raise InputError(f"{path}: dataset {name!r} is missing from this installation")
    return path


def emps() -> Path:
    """Path of the EMPS benchmark record ``DATA_EMPS.csv`` (columns ``t_s`` [s], ``qm_m``
    motor-side position [m], ``qg_m`` reference [m], ``vir_V`` drive input [V], ``force_N``
    [N] = 35.15065188248547 N/V · vir).
    """
    return dataset_path("emps")
