"""How trackopt compiles its programs: the XLA flags and per-program compiler options (:mod:`.flags`),
programs compiled ahead of time or evaluated from inside a trace (:mod:`.staging`), the traced-program
cache with its one switch (:mod:`.cache`), and the lock a design run's threads run their programs under
(:mod:`.lock`). Private: nothing here changes what a program computes, only how
fast it is built; the one public handle is :func:`trackopt.clear_caches`."""

from .cache import (PROGRAM_CACHE_ENV, cached_program, clear_caches, enable_compilation_cache, identified_program,
                    program_cache_dir, program_identity, programs_kept, shape_structs, value_fingerprint)
from .flags import (configure_xla_cpu, cpu_devices_one_at_a_time, once_program_options,
                    program_options)
from .lock import EXECUTION_LOCK, ExecutionLock
from .staging import compile_now, evaluate_now, exportable, fast_jit, jit_entry

__all__ = ["configure_xla_cpu", "program_options", "once_program_options",
           "cpu_devices_one_at_a_time", "EXECUTION_LOCK", "ExecutionLock", "fast_jit", "compile_now", "evaluate_now",
           "exportable", "jit_entry",
           "enable_compilation_cache", "program_cache_dir", "programs_kept", "clear_caches", "value_fingerprint",
           "program_identity", "cached_program", "identified_program", "shape_structs", "PROGRAM_CACHE_ENV"]
