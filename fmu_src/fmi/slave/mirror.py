"""The front's mirror: values published, inputs kept, the native step and the native equations."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass

from pythonfmu.enums import Fmi2Causality, Fmi2Status
from pythonfmu.variables import Real, String

__all__ = ["FRONT_CHANNEL", "MIRROR_VR", "Mirror", "NativeEquations", "NativeStep"]

# fmi2SetString of this value reference (in no model description) hands the slave the address
# of the front's mirror (fmu_src/fmi/front): a header of 16 uint64 (mirror_header there),
# then a double per value reference, then a dirty byte per value reference.
MIRROR_VR = 0x7FFFFFFF
_MIRROR_HEADER_WORDS = 16
_MIRROR_HEADER_BYTES = 8 * _MIRROR_HEADER_WORDS
# the header's words
(_GENERATION, _SLOTS, _CONSUMES, _PENDING, _STEP_FUNCTION, _STEP_CONTEXT, _CONTEXT_BYTES, _N_INPUTS,
 _INPUT_REFS, _INPUT_MIN, _INPUT_MAX, _N_OUTPUTS, _OUTPUT_REFS, _NATIVE_STEPS, _MODEL_EXCHANGE,
 _EQUATIONS) = range(16)

# The log category on which a slave tells the front the time its outputs hold after a refused
# step (fmi2LastSuccessfulTime); the front reads it and passes it on to nobody.
FRONT_CHANNEL = "frontChannel"


@dataclass(frozen=True)
class NativeStep:
    """A step in native code that the FMI front may make without entering Python.

    ``function`` is the address of a C function ``int step(void *context,
    double t_end, const double *inputs, double *outputs)`` that advances
    ``context`` (the step's complete state, ``context_bytes`` long) to
    ``t_end`` with ``inputs`` held and writes ``outputs``; it returns 0 for
    a completed step, anything else for a step the slave must make itself
    (the front then restores the context and forwards the call).
    ``inputs`` and ``outputs`` are the FMI names in the function's order;
    ``bounds`` the (min, max) of each input beyond which the slave refuses
    the step.  See docs/fmi-boundary.md.
    """

    function: int
    context: int
    context_bytes: int
    inputs: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class NativeEquations:
    """A model's equations in native code, which the FMI front evaluates for Model Exchange.

    ``function`` is the address of a C function ``int equations(void
    *context, const double *inputs, const double *x, double *dx, double *z,
    double *outputs)`` giving at the states ``x`` (``states``, in the order
    of ModelStructure/Derivatives) with ``inputs`` held the derivatives
    ``dx``, the event indicators ``z`` and the ``outputs`` (any may be NULL;
    ``z`` is always made; 0: ``dx`` and ``outputs`` are made, k > 0: they
    cannot be, for the reason ``failures[k - 1]``).  ``terminal`` names the
    Boolean output that becomes true where an event indicator reaches zero,
    ``reasons`` what each indicator's zero means.  ``owner`` keeps the
    context alive while it is offered.  See docs/fmi-boundary.md.
    """

    function: int
    context: int
    owner: object
    inputs: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    terminal: str
    reasons: tuple[str, ...]
    failures: tuple[str, ...]


class _Equations(ctypes.Structure):
    """``native_equations`` of the front (front.h)."""

    _fields_ = tuple((name, ctypes.c_uint64) for name in (
        "function", "context", "n_inputs", "input_refs", "input_min", "input_max", "n_outputs", "output_refs",
        "n_states", "state_refs", "n_indicators", "terminal_ref", "reasons", "n_failures", "failures"))


def _texts(texts: tuple[str, ...]) -> ctypes.Array:
    """The texts one after the other, each ended by a NUL."""
    data = b"".join(t.encode() + b"\0" for t in texts) or b"\0"
    return ctypes.create_string_buffer(data, len(data))


class Mirror:
    """A slave's side of the mirror (docs/fmi-boundary.md)."""

    #: made for Model Exchange (the front says so in the mirror)
    model_exchange = False

    # -- the front's mirror ---------------------------------------------------------------
    def ready_to_publish(self) -> bool:
        """Whether the outputs are cheap to give after each call (default: never)."""
        return False

    def quick_publisher(self, reals: list[str], others: list[str]) -> Callable[[], tuple[list, list]] | None:  # noqa: ARG002
        """A function giving the values of ``reals`` and ``others`` (in these orders) for the mirror.

        Default None: they are read as fmi2Get* reads them.  A subclass may
        return a quicker way; it must give exactly what the getters would.
        """
        return None

    def _attach_mirror(self, address: str) -> None:
        """Take the front's mirror: publish inputs and outputs there, take inputs from it."""
        base = int(address)
        header = (ctypes.c_uint64 * _MIRROR_HEADER_WORDS).from_address(base)
        slots = int(header[_SLOTS])
        if not self.vars or max(self.vars) >= slots:
            return  # not this FMU's front: leave it forwarding every call
        self._mirror_values = (ctypes.c_double * slots).from_address(base + _MIRROR_HEADER_BYTES)
        self._mirror_dirty = (ctypes.c_ubyte * slots).from_address(base + _MIRROR_HEADER_BYTES + 8 * slots)
        shown = [(vr, v) for vr, v in sorted(self.vars.items())
                 if v.causality in (Fmi2Causality.input, Fmi2Causality.output) and not isinstance(v, String)]
        self._mirror_reals = [vr for vr, v in shown if isinstance(v, Real)]
        self._mirror_others = [(vr, v.getter) for vr, v in shown if not isinstance(v, Real)]
        self._mirror_inputs = [(vr, v.name) for vr, v in shown
                               if isinstance(v, Real) and v.causality == Fmi2Causality.input]
        self._quick = self.quick_publisher([self.vars[vr].name for vr in self._mirror_reals],
                                           [self.vars[vr].name for vr, _ in self._mirror_others])
        reals = self._mirror_reals
        self._mirror_span = (reals[0], reals[-1] + 1) if reals and reals == list(
            range(reals[0], reals[-1] + 1)) else None
        self._mirror = header
        self._native_seen = int(header[_NATIVE_STEPS])
        self.model_exchange = bool(header[_MODEL_EXCHANGE])
        header[_CONSUMES] = 1  # the front may keep inputs for fmi2DoStep

    def native_step(self) -> NativeStep | None:
        """The native step the front may make in the slave's present state (default: none)."""
        return None

    def native_equations(self) -> NativeEquations | None:
        """The native equations for Model Exchange at the values set now (default: none)."""
        return None

    def offer_equations(self) -> None:
        """Tell the front which native equations it may evaluate now (Model Exchange only).

        Made after every call that reaches the slave; a slave whose equations
        change within a call (a new model for new values) calls it itself.
        The offer replaced is kept until the new one is in place.
        """
        header = self._mirror
        if header is None or not self.model_exchange:
            return
        offer = self.native_equations()
        if offer is None:
            header[_EQUATIONS] = 0
            self._equations = None
            return
        if self._equations is not None and self._equations[0] == offer:
            return
        refs = {v.name: vr for vr, v in self.vars.items()}
        arrays = ((ctypes.c_uint32 * len(offer.inputs))(*(refs[n] for n in offer.inputs)),
                  (ctypes.c_double * len(offer.inputs))(*(low for low, _ in offer.bounds)),
                  (ctypes.c_double * len(offer.inputs))(*(high for _, high in offer.bounds)),
                  (ctypes.c_uint32 * len(offer.outputs))(*(refs[n] for n in offer.outputs)),
                  (ctypes.c_uint32 * len(offer.states))(*(refs[n] for n in offer.states)),
                  _texts(offer.reasons), _texts(offer.failures))
        address = [ctypes.addressof(a) for a in arrays]
        table = _Equations(function=offer.function, context=offer.context, n_inputs=len(offer.inputs),
                           input_refs=address[0], input_min=address[1], input_max=address[2],
                           n_outputs=len(offer.outputs), output_refs=address[3], n_states=len(offer.states),
                           state_refs=address[4], n_indicators=len(offer.reasons),
                           terminal_ref=refs[offer.terminal], reasons=address[5],
                           n_failures=len(offer.failures), failures=address[6])
        header[_EQUATIONS] = ctypes.addressof(table)
        self._equations = (offer, table, arrays)  # the old offer goes only now

    def native_steps_taken(self) -> None:
        """The front made native steps since the slave last ran: bring its Python side up to date.

        The inputs in ``values`` are updated already.
        """

    def _offer_native_step(self) -> None:
        """Tell the front which native step it may make now (or that it may make none)."""
        header = self._mirror
        offer = self.native_step() if self.ready_to_publish() else None
        if offer is None:
            header[_STEP_FUNCTION] = 0
            self._offered = None
            return
        if self._offered is None or self._offered[0] != offer:
            refs = {v.name: vr for vr, v in self.vars.items()}
            arrays = ((ctypes.c_uint32 * len(offer.inputs))(*(refs[n] for n in offer.inputs)),
                      (ctypes.c_double * len(offer.inputs))(*(low for low, _ in offer.bounds)),
                      (ctypes.c_double * len(offer.inputs))(*(high for _, high in offer.bounds)),
                      (ctypes.c_uint32 * len(offer.outputs))(*(refs[n] for n in offer.outputs)))
            self._offered = (offer, arrays)
        arrays = self._offered[1]
        header[_STEP_FUNCTION] = 0  # while the offer changes
        header[_STEP_CONTEXT], header[_CONTEXT_BYTES] = offer.context, offer.context_bytes
        header[_N_INPUTS], header[_N_OUTPUTS] = len(offer.inputs), len(offer.outputs)
        header[_INPUT_REFS], header[_INPUT_MIN], header[_INPUT_MAX], header[_OUTPUT_REFS] = (
            ctypes.addressof(a) for a in arrays)
        header[_STEP_FUNCTION] = offer.function

    def _catch_up(self) -> None:
        """After native steps of the front: the inputs they took, then :meth:`native_steps_taken`."""
        header = self._mirror
        if header is None or header[_NATIVE_STEPS] == self._native_seen:
            return
        self._native_seen = int(header[_NATIVE_STEPS])
        mirrored, values = self._mirror_values, self.values
        for vr, name in self._mirror_inputs:
            values[name] = mirrored[vr]
        self.native_steps_taken()

    def _publish(self) -> None:
        """Give the front what fmi2Get* would answer now for the inputs and outputs, and the native step."""
        header = self._mirror
        if header is None:
            return
        try:
            self._offer_native_step()
        except Exception as err:  # noqa: BLE001 - no exception leaves the slave; the steps stay in Python
            header[_STEP_FUNCTION] = 0
            self._offered = None
            self.log(f"the native step is not offered: {type(err).__name__}: {err}", Fmi2Status.ok)
        try:
            self.offer_equations()
        except Exception as err:  # noqa: BLE001 - no exception leaves the slave; the front says what is missing
            header[_EQUATIONS] = 0
            self._equations = None
            self.log(f"the native equations are not offered: {type(err).__name__}: {err}", Fmi2Status.ok)
        if not self.ready_to_publish():
            return
        self._publishing, self._publish_refused = True, False
        try:
            if self._quick is not None:
                reals, others = self._quick()
            else:
                reals = self._get_reals(self._mirror_reals)
                others = [getter() for _, getter in self._mirror_others]
        except Exception:  # noqa: BLE001 - not published: the forwarded getter reports it
            return
        finally:
            self._publishing = False
        if self._publish_refused:
            return
        mirrored = self._mirror_values
        if self._mirror_span is not None:
            mirrored[self._mirror_span[0]:self._mirror_span[1]] = reals
        else:
            for vr, value in zip(self._mirror_reals, reals):
                mirrored[vr] = value
        for (vr, _), value in zip(self._mirror_others, others):
            mirrored[vr] = float(value)
        header[_GENERATION] += 1

    def _take_inputs(self) -> None:
        """The inputs the front kept since the last step."""
        header = self._mirror
        if header is None or not header[_PENDING]:
            return
        dirty, mirrored, values = self._mirror_dirty, self._mirror_values, self.values
        for vr, name in self._mirror_inputs:
            if dirty[vr]:
                values[name] = mirrored[vr]
                dirty[vr] = 0
        header[_PENDING] = 0
