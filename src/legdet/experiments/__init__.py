"""The paper's experiments and legdet's benchmarks, apart from the library.

``reproduce``, the paper's tables and protocols, timing, label quality, the default-model recipe
and every ``legdet bench``. Only the command line imports this package; nothing in the library
does.
"""
