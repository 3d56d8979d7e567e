"""The machine a benchmark ran on, recorded beside its figures.

Apart from :mod:`legdet.experiments.bench.core` so that the benchmarks of the runtime
(``legdet bench startup``) run in an install without the ``train`` extra.
"""

from __future__ import annotations

import os
import platform

import numpy as np

__all__ = ["machine"]


def machine() -> dict[str, str]:
    """Describe the machine the figures come from."""
    import numba  # noqa: PLC0415

    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:  # noqa: PTH123
            for line in info:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
    }
