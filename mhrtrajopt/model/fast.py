"""Low-overhead numeric evaluation of CasADi Functions.

Calling a ``casadi.Function`` with NumPy arrays converts every argument to a
``DM`` and back, about 40 us per call for the model's Functions; an
integrator that evaluates the dynamics thousands of times per hop spends
most of its time there. :class:`FastFunction` evaluates the same Function
through CasADi's buffer interface on preallocated NumPy arrays (about 1 us).
It evaluates exactly the wrapped Function; it is not a second model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["FastFunction"]


class FastFunction:
    """Evaluate a CasADi Function on dense float inputs with preallocated buffers.

    Parameters
    ----------
    function : casadi.Function
        Function with dense numeric inputs and outputs.

    Notes
    -----
    Not thread-safe (the buffers are shared); each process or thread should
    wrap its own copy. Outputs are returned as fresh 1-D arrays.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._buffer, self._trigger = function.buffer()
        self._inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, arr in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(arr))

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        if len(args) != len(self._inputs):
            raise TypeError(f"{self.function.name()} takes {len(self._inputs)} inputs, got {len(args)}")
        for buf, value in zip(self._inputs, args):
            buf[:] = value
        self._trigger()
        return tuple(out.copy() for out in self._outputs)

    def __getstate__(self):  # rebuild buffers after pickling (process pools)
        return {"function": self.function}

    def __setstate__(self, state):
        self.__init__(state["function"])
