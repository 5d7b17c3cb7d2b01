"""What each FMU carries besides its model: ``documentation/index.html`` and the icon ``model.png``.

The page is generated from the built FMU's own ``modelDescription.xml``
(read with ``fmpy.read_model_description``), so its interface table cannot
disagree with the model description; the prose around it is
:data:`TEXT`.  Everything is inline (styles, the SVG drawing of the
bicycle): the page renders offline.  The icons are drawn with matplotlib
(Agg) at build time, without the metadata that would change between builds.
"""

from __future__ import annotations

import html
import io
import math
import sys
from pathlib import Path

__all__ = ["TEXT", "bicycle_svg", "icon_png", "index_html"]

# the benchmark bicycle's geometry (Meijaard 2007), for the drawings
_W, _C, _LAMBDA, _RR, _RF = 1.02, 0.08, math.pi / 10, 0.3, 0.35
_XB, _ZB, _XH, _ZH = 0.3, 0.9, 0.9, 0.7  # mass centres, height up


def _axis_point(s: float) -> tuple[float, float]:
    """The point at distance ``s`` up the steer axis from its ground point."""
    return _W + _C - s * math.sin(_LAMBDA), s * math.cos(_LAMBDA)


def _frame_lines() -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The bicycle's frame as segments (side view, metres, X forward, Z up)."""
    hub_r, hub_f = (0.0, _RR), (_W, _RF)
    bracket, seat = (0.42, 0.28), (0.3, 0.82)
    head_low, head_high, bar = _axis_point(0.72), _axis_point(0.92), _axis_point(1.02)
    return [(hub_r, bracket), (hub_r, seat), (seat, bracket), (bracket, head_low), (seat, head_high),
            (head_low, bar), (hub_f, head_low), ((bar[0] - 0.12, bar[1] + 0.02), (bar[0] + 0.06, bar[1])),
            ((seat[0] - 0.1, seat[1] + 0.02), (seat[0] + 0.08, seat[1] + 0.02))]


def bicycle_svg() -> str:
    """An inline SVG: the bicycle's side view and a top view, with the coordinates of the model."""
    s, ox, oy = 300.0, 110.0, 380.0

    def p(x: float, z: float) -> str:
        return f"{ox + s * x:.1f},{oy - s * z:.1f}"

    def line(a: tuple[float, float], b: tuple[float, float], extra: str = "") -> str:
        return f'<polyline points="{p(*a)} {p(*b)}" {extra}/>'

    parts = [
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 800 450" width="800" height="450" '
        'role="img" aria-label="The bicycle with its coordinates">',
        "<defs><marker id='arrow' viewBox='0 0 10 10' refX='9' refY='5' markerWidth='7' markerHeight='7' "
        "orient='auto-start-reverse'><path d='M0,0 L10,5 L0,10 z' fill='#b22'/></marker></defs>",
        '<g fill="none" stroke="#222" stroke-width="2">',
        f'<line x1="10" y1="{oy}" x2="{ox + 430}" y2="{oy}" stroke="#888"/>',
        f'<circle cx="{ox}" cy="{oy - s * _RR}" r="{s * _RR}"/>',
        f'<circle cx="{ox + s * _W}" cy="{oy - s * _RF}" r="{s * _RF}"/>',
        *(line(a, b) for a, b in _frame_lines()),
        line(_axis_point(-0.08), _axis_point(1.2), 'stroke="#26a" stroke-dasharray="6 4" stroke-width="1.5"'),
        line(( _W + _C, 0.0), (_W + _C, 0.45), 'stroke="#26a" stroke-width="1" stroke-dasharray="2 3"'),
        "</g>",
        '<g fill="#222">',
        f'<circle cx="{ox + s * _XB}" cy="{oy - s * _ZB}" r="6"/><circle cx="{ox + s * _XH}" '
        f'cy="{oy - s * _ZH}" r="5"/>',
        "</g>",
        '<g stroke="#b22" stroke-width="2" fill="none" marker-end="url(#arrow)">',
        f'<line x1="{ox}" y1="{oy}" x2="{ox + 80}" y2="{oy}"/>',
        f'<line x1="{ox}" y1="{oy}" x2="{ox}" y2="{oy - 60}"/>',
        f'<path d="M{ox + 18},{oy - s * _RR - 20} A 26 26 0 0 1 {ox + 26},{oy - s * _RR + 10}"/>',
        "</g>",
        f'<g fill="none" stroke="#b22" stroke-width="1.5"><circle cx="{ox - 22}" cy="{oy + 22}" r="8"/>'
        f'<path d="M{ox - 28},{oy + 16} l12,12 M{ox - 16},{oy + 16} l-12,12"/></g>',
        '<g font-family="sans-serif" font-size="14" fill="#222">',
        f'<text x="{ox + 84}" y="{oy + 5}" fill="#b22">X (forward)</text>',
        f'<text x="{ox - 62}" y="{oy - 48}" fill="#b22">Z (up)</text>',
        f'<text x="{ox - 66}" y="{oy + 48}" fill="#b22">Y (left, into the page)</text>',
        f'<text x="{ox + 34}" y="{oy - s * _RR + 18}" fill="#b22">pitch \u03bc (front down +)</text>',
        f'<text x="{ox + s * (_W + _C) + 8}" y="{oy - 120}" fill="#26a">\u03bb</text>',
        f'<text x="{ox + s * _axis_point(1.2)[0] + 8}" y="{oy - s * _axis_point(1.2)[1] - 8}" '
        'fill="#26a">steer axis, steer \u03c8 (left +)</text>',
        f'<text x="{ox + s * _XB + 10}" y="{oy - s * _ZB - 6}">B</text>',
        f'<text x="{ox + s * _XH + 10}" y="{oy - s * _ZH - 6}">H</text>',
        f'<text x="{ox + s * _W - 6}" y="{oy + 38}">front contact (c behind the axis)</text>',
        f'<text x="{ox - 12}" y="{oy + 62}">rear contact P = (x, y); roll \u03b1 about the heading, '
        "left +</text>",
        f'<text x="{ox + 150}" y="{oy + 22}">w</text>',
        "</g>",
        f'<line x1="{ox}" y1="{oy + 10}" x2="{ox + s * _W}" y2="{oy + 10}" stroke="#555" '
        'stroke-width="1" marker-start="url(#arrow)" marker-end="url(#arrow)"/>',
    ]
    # top view: X right, Y up; the heading at yaw theta from X, counter-clockwise
    tx, ty, theta, length = 600.0, 340.0, math.radians(28), 150.0
    hx, hy = tx + length * math.cos(theta), ty - length * math.sin(theta)
    parts += [
        '<g stroke="#b22" stroke-width="2" fill="none" marker-end="url(#arrow)">',
        f'<line x1="{tx}" y1="{ty}" x2="{tx + 170}" y2="{ty}"/>',
        f'<line x1="{tx}" y1="{ty}" x2="{tx}" y2="{ty - 170}"/>',
        f'<path d="M{tx + 60},{ty} A 60 60 0 0 0 {tx + 60 * math.cos(theta):.1f},'
        f'{ty - 60 * math.sin(theta):.1f}"/>',
        "</g>",
        f'<line x1="{tx}" y1="{ty}" x2="{hx:.1f}" y2="{hy:.1f}" stroke="#222" stroke-width="5"/>',
        f'<circle cx="{tx}" cy="{ty}" r="4" fill="#222"/>',
        '<g font-family="sans-serif" font-size="14" fill="#222">',
        f'<text x="{tx + 120}" y="{ty + 20}" fill="#b22">X</text>',
        f'<text x="{tx - 22}" y="{ty - 155}" fill="#b22">Y</text>',
        f'<text x="{tx + 66}" y="{ty - 12}" fill="#b22">yaw \u03b8</text>',
        f'<text x="{tx - 30}" y="{ty + 24}">P (rear contact)</text>',
        f'<text x="{tx - 20}" y="{ty - 200}">top view (Z towards you)</text>',
        "</g>",
        "</svg>",
    ]
    return "\n".join(parts)


def _png(figure: object) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", metadata={"Software": None})
    return buffer.getvalue()


def icon_png(name: str) -> bytes:
    """The FMU's icon (256 x 256 pixels): the bicycle's side view, or the rider's controller block."""
    import matplotlib as mpl

    mpl.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, FancyArrow, FancyBboxPatch

    figure = Figure(figsize=(2.56, 2.56), dpi=100)
    ax = figure.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set_aspect("equal")
    if name == "Bicycle":
        ax.set_xlim(-0.42, 1.52)
        ax.set_ylim(-0.5, 1.44)
        ax.plot([-0.4, 1.5], [0, 0], color="0.5", lw=2)
        for x, r in ((0.0, _RR), (_W, _RF)):
            ax.add_patch(Circle((x, r), r, fill=False, lw=5, color="#223"))
        for a, b in _frame_lines():
            ax.plot([a[0], b[0]], [a[1], b[1]], color="#b22", lw=5, solid_capstyle="round")
    else:
        ax.set_xlim(0, 10)
        ax.set_ylim(0, 10)
        ax.add_patch(FancyBboxPatch((2.3, 2.6), 5.4, 4.8, boxstyle="round,pad=0.2", fc="#e8eef8",
                                    ec="#26a", lw=4))
        ax.text(5, 5.6, "K(v)", ha="center", va="center", fontsize=30, color="#223")
        ax.text(5, 3.6, "rider", ha="center", va="center", fontsize=16, color="#223")
        for y in (3.6, 5.0, 6.4):
            ax.add_patch(FancyArrow(0.3, y, 1.7, 0, width=0.18, head_width=0.6, head_length=0.5,
                                    color="#223"))
        for y in (4.2, 5.8):
            ax.add_patch(FancyArrow(8.0, y, 1.4, 0, width=0.18, head_width=0.6, head_length=0.5,
                                    color="#b22"))
    return _png(figure)


_REFERENCES = """<ol>
<li>M. Frosali, F. Ricci, <em>A nonlinear mathematical model for a bicycle</em> (the model's source; the
project's erratum list is docs/seed-errata.md).</li>
<li>J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab, <em>Linearized dynamics equations for the
balance and steer of a bicycle: a benchmark and review</em>, Proc. R. Soc. A 463 (2007) 1955&ndash;1982.</li>
<li>P. Basu-Mandal, A. Chatterjee, J. M. Papadopoulos, <em>Hands-free circular motions of a benchmark
bicycle</em>, Proc. R. Soc. A 463 (2007) 1983&ndash;2003.</li>
<li>J. K. Moore, <em>Human control of a bicycle</em>, PhD dissertation, University of California, Davis,
2012.</li>
</ol>"""

_RUNTIME = """<p>Platform: <b>Linux x86-64</b> (<code>binaries/linux64</code>). The binary is the project's
FMI front (C), which checks every call against the FMI 2.0 calling sequence and calls the Python slave
itself; <b>the FMU starts its own Python</b>: the interpreter already running in the process (a Python
host), else the first usable of <code>$BICYCLE_FMU_PYTHON</code> (when set, the only one tried),
<code>$VIRTUAL_ENV/bin/python</code>, <code>$CONDA_PREFIX/bin/python</code>, then in every
<code>PATH</code> folder <code>python3</code> and <code>python3.13</code> &hellip; <code>python3.9</code>
(a pyenv shim stands for its root's versions), and the Python that built the FMU last. That Python must
be <b>CPython 3.9&ndash;3.13</b> with its shared libpython, and have <b>numpy</b>
(<code>python3 -m pip install numpy</code>); nothing else: pythonfmu need not be installed, the physics
package is bundled in the FMU's resources. If none is usable, <code>fmi2Instantiate</code> returns NULL
after one logged message listing every candidate with its reason and the fix for the nearest miss. No
<code>LD_PRELOAD</code> or <code>PYTHONPATH</code> is needed. The win64 binary is pythonfmu's own,
unchanged (a Python with numpy and pythonfmu on <code>PATH</code>, none of the front's checks, untested,
co-simulation only); there is no macOS binary.</p>"""

_BAD_INPUT = """<p><b>Bad input never crashes and never passes silently.</b> Invalid parameters or start
values, or values outside their declared min/max: <code>fmi2ExitInitializationMode</code> returns
<code>fmi2Error</code> after logging which value and why, and the instance stays in Initialization Mode, so
the value can be corrected. A NaN or infinite value is refused by <code>fmi2SetReal</code>
(<code>fmi2Error</code>, the previous value stays); a step size that is not positive, a call out of the FMI
calling sequence, an unknown value reference or a wrong type: <code>fmi2Error</code>, and nothing changes.
Errors always reach the logger, also with <code>loggingOn</code> false.</p>"""

TEXT: dict[str, dict[str, str]] = {
    "Bicycle": {
        "title": "Bicycle.fmu: the nonlinear Carvallo&ndash;Whipple bicycle",
        "model": """<p>Four rigid bodies (rear wheel R, rear frame with rider B, front frame H, front wheel
F) with knife-edge wheels rolling without slip, parameterized as Meijaard et al. (2007); the equations
follow Frosali and Ricci with trail. Each <code>fmi2DoStep</code> integrates the model with an
error-controlled Dormand&ndash;Prince 5(4) exactly to the end of the communication step (any step size;
the internal integrator, not the step, sets the accuracy, see <code>tolerance</code>); inputs are held
over the step. FMU state get/set/serialize saves everything, the integrator included.</p>
<p><b>Conventions.</b> Inertial X forward, Y left, Z up. Yaw &theta; counter-clockwise seen from above;
roll &alpha; positive leaning <b>left</b>; steer &psi; positive turning <b>left</b>; wheel angles relative
to the frame that carries the wheel, positive rolling forward; torques positive in the direction of the
angle they act on. <b>The pitch constraint:</b> pitch &mu; (positive front end down, measured from the
nominal configuration) is not a state: it is solved from the holonomic constraint that the front wheel
touches the ground, at every evaluation, so <code>pitch</code> follows from roll and steer. Meijaard's
parameters are given in his axes (x forward, y right, z down: so <code>zB</code> and <code>zH</code> are
negative).</p>""",
        "fall": """<p><b>A fall ends the run.</b> When |roll| reaches <code>rollLimit</code>, or the front
wheel turns across the frame (|steer| = &pi;/2, where the rolling constraints approach their
singularity), the step stops at that instant (located to 1e-9 s), <code>fallen</code> becomes true, the
outputs hold the state there, the log says why and when (&ldquo;... at t = 3.413255217 s&rdquo;), and
<code>fmi2DoStep</code> returns <code>fmi2Discard</code> with <code>fmi2Terminated</code> true
(<code>fmi2LastSuccessfulTime</code> is the fall instant). The third fall event is the rolling constraints
becoming singular (the front wheel folding under). Inputs beyond their physical bounds (declared
min/max) are refused at the step that receives them, naming the input, with the state kept. In Model
Exchange the falls are the three event indicators: at the zero the host's integrator locates,
<code>fmi2NewDiscreteStates</code> sets <code>fallen</code>, logs which event and when, and asks for
<code>terminateSimulation</code>; the states and the time cannot be moved on after it. Inputs beyond their
bounds are refused by <code>fmi2SetReal</code> there.</p>"""
        + _BAD_INPUT,
        "interfaces": """<p><b>Co-simulation</b> (<code>fmi2DoStep</code>, the FMU's own integrator) and
<b>Model Exchange</b> (the host's integrator) in one binary. The project's master, libcosim, fmpy and
fmusim take co-simulation unless told otherwise (fmpy <code>fmi_type="ModelExchange"</code>, fmusim
<code>--interface-type me</code>); OMSimulator with the FMU alone and PyFMI's <code>load_fmu</code> take
Model Exchange first. In Model Exchange the continuous states below are outputs of the same name; the FMI
front evaluates the native kernel's equations for them, its derivatives, outputs and event indicators,
without Python (the Python backend has no Model Exchange). With CVode at a tolerance of 1e-12 (and the
FMU's <code>tolerance</code> at 1e-12), a Model Exchange run gives the co-simulation run's roll, steer and
speed to 1e-6 and its fall time to 1e-8 s (docs/interface.md).</p>
<p>Event indicators: 1 <code>rollLimit - |roll|</code>; 2 <code>&pi;/2 - |steer|</code>; 3 the
singularity measure of the rolling constraints less 0.02 (docs/falls.md).</p>""",
        "verification": """<ul>
<li>Canonical matrices of the linearized nonlinear model equal Meijaard's published M, C1, K0, K2 to about
1e-14 relative; Table 2 eigenvalues to 1e-10; weave and capsize speeds to 1e-9 m/s:
<code>python -m pytest tests/test_linear.py</code>.</li>
<li>Basu-Mandal et al. (2007), Table 1: all nine accelerations within the table's rounding:
<code>python -m pytest tests/test_model.py -k basu_mandal</code>.</li>
<li>Energy conserved to better than 1e-9 (relative) over 10 s of unforced motion; front contact height
below 1e-12 m: <code>python -m pytest tests/test_model.py -k "energy or ground"</code>.</li>
<li>The paper's printed equations checked one by one (docs/seed-errata.md), the zero-caster model against
the exact one: <code>python -m pytest tests/test_seed_derivation.py tests/test_seed_model.py</code>.</li>
<li>Through this FMU (fmpy and libcosim): small perturbations follow the linear solution to 1 % of peak at
5 and 3 m/s; energy conserved to 1e-7 over 10 s; 1, 10 and 100 ms communication steps agree to the
tolerance; state restore repeats a step bit for bit:
<code>python -m pytest tests/test_bicycle_fmu.py</code>.</li>
<li>Model Exchange: its calling sequence, the fall as a state event, the project's C host integrating it
as scipy's DOP853 does, fmpy's CVode against the co-simulation run:
<code>python -m pytest tests/test_fmi_model_exchange.py</code>.</li>
<li>The eigenvalue plot (weave and capsize speeds): <code>python examples/eigenvalues.py</code>; the
stability plot: <code>python docs/scripts/stability_plot.py --out results/stability.png</code>.</li>
</ul>""",
    },
    "Rider": {
        "title": "Rider.fmu: a rider balancing and steering the bicycle",
        "model": """<p>A control law with direct feedthrough: its outputs follow from the inputs at the
current communication point and its internal state (the speed loop's integral, which advances in
<code>fmi2DoStep</code>). Inner loop: steer torque from roll, steer and their rates, gain-scheduled with
speed: <code>controller = 1</code> an LQR of the linearized bicycle at the current speed (the rider
carries the 26 Meijaard parameters, so one parameter set binds both FMUs), <code>controller = 0</code> a
hand-tuned &ldquo;steer into the fall&rdquo; law; both track a roll reference with the steady-turn
feedforward. Outer loop: preview path following turns the manoeuvre's path into heading and roll
references. A PI loop with anti-windup sets the drive torque; both torques saturate. Manoeuvres
(<code>maneuver</code>): 0 straight, 1 lane change, 2 steady turn, 3 slalom, laid out from the bicycle's
start pose.</p>
<p><b>Conventions</b> are the bicycle's (Bicycle.fmu): X forward, Y left, Z up, yaw counter-clockwise,
roll and steer positive to the left; connect its inputs <code>x, y, yaw, roll, rollRate, steer,
steerRate, speed</code> to the bicycle's outputs of the same names and its outputs
<code>steerTorque, driveTorque</code> to the bicycle's inputs. The bicycle's pitch is solved from its
holonomic constraint and is not needed here.</p>""",
        "interfaces": """<p><b>Co-simulation</b> only: the speed loop's integral is an internal state
that advances in <code>fmi2DoStep</code> with the measurements held over the step, a sampled controller,
which Model Exchange (inputs that change continuously) cannot state.</p>""",
        "fall": """<p><b>At a fall</b> of the bicycle it is the bicycle that ends the run
(<code>fmi2Discard</code>, terminated); the rider has no fall of its own and keeps answering for the last
inputs it received.</p>""" + _BAD_INPUT,
        "verification": """<ul>
<li>The rider riding the bicycle (co-simulation, 10 ms): after a 50 N push at 2, 3, 5, 8 m/s peak roll
0.006&ndash;0.008 rad; lane change within 0.03 m of 3.5 m after 8 s; steady turn radius 9.86 m for 10 m;
convergence to the monolithic closed loop at first order: <code>python -m pytest tests/test_cosim.py</code>;
<code>python -m cosim run lane-change --out results</code> draws the lane change.</li>
<li>The control law, its saturations and declared dependencies:
<code>python -m pytest tests/test_rider_fmu.py tests/test_rider.py</code>.</li>
</ul>""",
    },
}

_STYLE = """body{font-family:sans-serif;max-width:62em;margin:1em auto;padding:0 1em;color:#222;
line-height:1.4}table{border-collapse:collapse;font-size:90%}
td,th{border:1px solid #bbb;padding:2px 6px;text-align:left;vertical-align:top}th{background:#eee}
code{background:#f4f4f4}h1{font-size:160%}dt{font-weight:bold}"""


def _cell(value: object, css: str) -> str:
    text = "" if value is None else str(value)
    return f'<td class="{css}">{html.escape(text)}</td>'


# pi/n for the denominators a bound or default is spelled with, and the multiples k * pi / n tried
_PI_DENOMINATORS = (1, 2, 3, 4, 5, 6, 8, 10, 12, 18, 20, 36, 180)


def _pi_fraction(x: float) -> str | None:
    """``x`` as ``kπ/n`` when it is that double exactly (k up to 2n), else None."""
    for n in _PI_DENOMINATORS:
        for k in range(1, 2 * n + 1):
            if math.gcd(k, n) == 1 and abs(x) == k * math.pi / n:
                sign = "-" if x < 0 else ""
                return f"{sign}{'' if k == 1 else k}\u03c0{'' if n == 1 else f'/{n}'}"
    return None


def readable(text: str | None) -> str:
    """A declared min, max or start as a reader takes it in.

    Integers as they are; the smallest positive double (the bound of a
    quantity that must be above 0) as ``> 0``; multiples of pi (and the
    doubles just inside them, an open bound) as ``π/2``, ``< π/2``;
    anything else to 6 significant digits.  The exact text stays in the
    cell's ``data-value``.
    """
    if text is None:
        return ""
    try:
        x = float(text)
    except ValueError:
        return text
    if not math.isfinite(x) or x == 0.0:
        return "0" if x == 0.0 else text
    if abs(x) == sys.float_info.min:
        return "> 0" if x > 0 else "< 0"
    fraction = _pi_fraction(x)
    if fraction:
        return fraction
    inside = _pi_fraction(math.nextafter(x, math.copysign(math.inf, x)))
    if inside:
        return ("< " if x > 0 else "> ") + inside
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.6g}"


def _number_cell(value: str | None, css: str) -> str:
    """A min, max or start cell: readable text, the exact text as ``data-value`` and tooltip."""
    if value is None:
        return f'<td class="{css}"></td>'
    exact = html.escape(str(value), quote=True)
    return f'<td class="{css}" data-value="{exact}" title="{exact}">{html.escape(readable(str(value)))}</td>'


def _states_table(md: object) -> str:
    """The continuous states of Model Exchange as a table ("" without Model Exchange)."""
    if md.modelExchange is None:
        return ""
    rows = "".join(
        f"<tr><td>{i}</td><td><code>{html.escape(u.variable.derivative.name)}</code></td>"
        f"<td>{html.escape(u.variable.derivative.unit or '')}</td><td><code>{html.escape(u.variable.name)}"
        f"</code></td><td>{html.escape(u.variable.unit or '')}</td></tr>"
        for i, u in enumerate(md.derivatives, start=1))
    return (f"<p>{md.numberOfContinuousStates} continuous states, {md.numberOfEventIndicators} event "
            'indicators:</p><table id="states"><thead><tr><th>#</th><th>state</th><th>unit</th>'
            f"<th>derivative</th><th>unit</th></tr></thead><tbody>{rows}</tbody></table>")


def index_html(name: str, fmu: Path) -> str:
    """The page ``documentation/index.html`` of the FMU ``fmu`` (its model description read from it)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    text = TEXT[name]
    rows = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        rows.append(f'<tr id="var-{html.escape(v.name)}">' + "".join((
            f'<td class="name"><code>{html.escape(v.name)}</code></td>', _cell(v.causality, "causality"),
            _cell(v.variability, "variability"), _cell(v.type, "type"), _cell(unit, "unit"),
            _number_cell(v.min, "min"), _number_cell(v.max, "max"),
            _number_cell(v.start, "start") if v.type != "Boolean" else _cell(v.start, "start"),
            _cell(v.description, "description"))) + "</tr>")
    experiment = md.defaultExperiment
    meta = [("FMI version", md.fmiVersion), ("model", md.modelName), ("GUID", md.guid),
            ("version", md.version), ("author", md.author), ("copyright", md.copyright),
            ("license", md.license), ("generation tool", md.generationTool),
            ("generated", md.generationDateAndTime),
            ("default experiment", f"{experiment.startTime} to {experiment.stopTime} s, "
                                   f"communication step {experiment.stepSize} s, tolerance "
                                   f"{experiment.tolerance}"),
            ("interfaces", "co-simulation" + (", Model Exchange" if md.modelExchange else ""))]
    drawing = bicycle_svg() if name == "Bicycle" else ""
    body = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        f"<title>{md.modelName}</title>", f"<style>{_STYLE}</style>", "</head>", "<body>",
        f"<h1>{text['title']}</h1>",
        f"<p>{html.escape(md.description or '')}</p>",
        '<img src="../model.png" alt="icon" width="96" height="96" style="float:right">',
        "<h2>The model</h2>", text["model"],
        f"<figure>{drawing}<figcaption>Left: side view from the right, the benchmark bicycle to scale, "
        "mass centres B and H. Right: top view.</figcaption></figure>" if drawing else "",
        "<h2>Interface</h2>",
        "<p>Generated from this FMU's modelDescription.xml. Units are SI; ranges are the declared min and "
        "max, enforced when the instance leaves Initialization Mode (parameters) or at the step (inputs); "
        "<i>start</i> is the default.  Numbers are shown to 6 significant digits, multiples of &pi; as "
        "such; &gt; 0 is the smallest positive double (the quantity must be positive), &lt; &pi;/2 the "
        "double just below &pi;/2 (an open interval); hover over a number for its exact value.</p>",
        '<table id="interface"><thead><tr><th>name</th><th>causality</th><th>variability</th><th>type</th>'
        "<th>unit</th><th>min</th><th>max</th><th>start</th><th>meaning</th></tr></thead><tbody>",
        *rows, "</tbody></table>",
        "<h2>Interfaces</h2>", text["interfaces"], _states_table(md),
        "<h2>At a fall and on bad input</h2>", text["fall"],
        "<h2>Run-time needs</h2>", _RUNTIME,
        "<h2>Verification</h2>",
        "<p>From a checkout of the project (<code>make test</code> runs everything):</p>",
        text["verification"],
        "<h2>References</h2>", _REFERENCES,
        "<h2>About this FMU</h2>", "<dl>",
        *(f"<dt>{k}</dt><dd>{html.escape(str(v))}</dd>" for k, v in meta), "</dl>",
        "</body>", "</html>", ""]
    return "\n".join(body)
