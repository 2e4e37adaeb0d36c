"""ProxQP, loaded as its generic (SSE2) build so that a run is bit-reproducible.

On an AVX2/AVX512 machine `import proxsuite` loads the build vectorised for it, and that build
returns different last bits for the same problem from one process to the next (measured: the
walking MPC's first y-axis solve of the walk scenario, identical inputs, two results in two
processes; the WBC likewise), presumably because its 32/64-byte vector loads split each array
into an unaligned head and aligned blocks wherever the allocator happened to put it, and malloc
guarantees 16 bytes only. 64-byte-aligned input copies made fresh solvers agree within a process
but not across processes (ProxQP's own workspace is allocated inside). The generic build's 16-byte
vectors always meet malloc's alignment: two processes gave identical runs, and it was as fast on
these small problems (the walking MPC's median solve time did not rise).

proxsuite picks the build in its package __init__ from `proxsuite.instructionset`; a stand-in for
that module claiming neither AVX2 nor AVX512 makes it load the generic one. This works only if
this module is imported before anything else imports proxsuite (every solver call of ours goes
through it: import `proxqp` from here); `GENERIC` says whether it did.
"""

from __future__ import annotations

import sys
import types

if "proxsuite" not in sys.modules:
    _stand_in = types.ModuleType("proxsuite.instructionset")
    _stand_in.has_AVX512F = _stand_in.has_AVX2 = lambda: False
    sys.modules["proxsuite.instructionset"] = _stand_in

import proxsuite

proxqp = proxsuite.proxqp
GENERIC = proxsuite._submodule.__name__ == "proxsuite.proxsuite_pywrap"

__all__ = ["GENERIC", "proxqp"]
