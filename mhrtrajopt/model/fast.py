"""Low-overhead numeric evaluation of CasADi Functions.

Calling a ``casadi.Function`` with NumPy arrays converts every argument to a
``DM`` and back, about 40 us per call for the model's Functions; an
integrator that evaluates the dynamics thousands of times per hop spends
most of its time there. :class:`FastFunction` evaluates the same Function
through CasADi's buffer interface on preallocated NumPy arrays (about 1 us).
It evaluates exactly the wrapped Function; it is not a second model.
"""

from __future__ import annotations

import threading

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
    Thread-safe: each thread evaluates through its own buffers (a
    ``threading.local``, made on the thread's first call; about 0.1 us per
    call, a third of what a lock costs), so simulations may run in a
    ``ThreadPoolExecutor``. Outputs are returned as fresh 1-D arrays.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._n_in = function.n_in()
        self._local = threading.local()  # the buffers are made on each thread's first call (many are never called)

    def _buffers(self) -> tuple[list[np.ndarray], list[np.ndarray], object, object]:
        """``(inputs, outputs, buffer, trigger)`` of one thread (the buffer must outlive the trigger)."""
        function = self.function
        buffer, trigger = function.buffer()
        inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, arr in enumerate(inputs):
            buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(outputs):
            buffer.set_res(i, memoryview(arr))
        return inputs, outputs, buffer, trigger

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        try:
            inputs, outputs, _, trigger = self._local.state
        except AttributeError:  # this thread's first call
            inputs, outputs, _, trigger = self._local.state = self._buffers()
        if len(args) != self._n_in:
            raise TypeError(f"{self.function.name()} takes {self._n_in} inputs, got {len(args)}")
        for buf, value in zip(inputs, args):
            buf[:] = value
        trigger()
        return tuple(out.copy() for out in outputs)

    def __getstate__(self):  # rebuild buffers after pickling (process pools)
        return {"function": self.function}

    def __setstate__(self, state):
        self.__init__(state["function"])
