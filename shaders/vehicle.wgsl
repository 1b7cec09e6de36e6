// The GPU twin of `src/sim/kernel.rs` (one step of one trajectory of a vehicle of N corners
// joined by a body) and of the loop of `src/sim/block.rs` (`integrate_block`, `Accumulator`,
// `MotionSums`), in f32.
//
// Names, loop shape and operation order follow the CPU code, so a difference is easy to spot.
// Where kernel.rs fuses a multiply-add (`mul_add`), this writes a * b + c and leaves contraction
// to the driver: GPU compilers fuse it anyway, and WGSL's explicit `fma` ran 10-20 % slower on
// lavapipe (measured on W1).
// One invocation integrates one trajectory: each dispatch advances it by up to `ctl.chunk`
// steps from where its `Track`s (per corner: state, compensated sums, step counter) stand, so a
// run is many dispatches of the same pipeline and no shader loop comes near llvmpipe's silent
// cut at 65 535 iterations. The host checks every step counter after the run.
//
// The vehicle: the host compiles this source once per vehicle (src/eval/gpu/pipelines.rs
// `source`), with its count of corners written into `CORNERS` (1: the quarter car, 2: the
// half car) and every line that starts `#per_corner` written out once per corner, `#c`
// replaced by the corner's index: the twin of kernel.rs `per_corner!`. A loop over the corners
// would not do: llvmpipe unrolls no loop whose body is this size, and every iteration counts
// toward the 65 535 (measured with a test shader: loops of 2 corners in a loop of 60 000 steps
// cut it at 16 384).
// Per-corner data lies at `CORNERS * i + c` (corner c of trajectory i) in `corners` and
// `tracks`; the quarter car's is where it always was.
//
// Every struct the host reads or writes is declared once in Rust with `wgsl_struct!`
// (src/sim/wgsl.rs): kernel.rs, block.rs and src/eval/gpu/layout.rs, whose `table` lists them
// in the order they are declared here; a test compares their member names, offsets and sizes
// with these, for each vehicle. Keep them in sync.

// Invocations per workgroup, chosen by the host.
override WG: u32 = 64u;
// Which `Stepper` of kernel.rs: 0 = LinearRk4, 1 = MrRk4, 2 = MrExactW. A pipeline constant,
// so the branches on it fold away when the pipeline is built: nothing branches per step.
override STEPPER: u32 = 1u;
// kernel.rs `BACK_TANH`: whether the "back" branch of the exact w flow is a tanh (β > γ,
// `w_back_rate > 0`) rather than linear (β = γ). The host sets it per pipeline.
override BACK_TANH: bool = false;
// Which damper of kernel.rs: 0 = FixedDamper, else SpencerDamper under the control law of
// kernel.rs `command`: 1 = Passive, 2 = Skyhook, 3 = SkyhookContinuous, 4 = Groundhook, 5 = Hybrid
// (`ControlLaw::ALL`). A pipeline constant like STEPPER.
override LAW: u32 = 0u;
// block.rs `WK`: whether the Wk cascade runs (`MetricSet::All`); without it the weighted sum
// stays 0 and the host reports no a_w. A pipeline constant like STEPPER.
override WK: bool = true;
// block.rs `FOLD`: nodes summed plainly before the sums are folded into the compensated ones.
const FOLD: u32 = 32u;
// The vehicle's corners, written in by the host (see the header).
const CORNERS: u32 = #corners;
// Whether the corners carry one rigid body (kernel.rs `RigidBody`, `Body::MOTION`) rather than
// each its own sprung mass (`Alone`, the quarter car, whose rates are already the car's).
const RIGID_BODY: bool = CORNERS > 1u;

// kernel.rs `Shared<f32>`: parameters every trajectory of a batch shares at one corner.
struct Shared {
    inv_sprung_mass: f32,
    inv_unsprung_mass: f32,
    sprung_mass: f32,
    tyre_stiffness: f32,
    lift_load: f32,
    k1: f32,
    gamma: f32,
    beta: f32,
    a: f32,
    inv_a: f32,
    y_alpha: f32,
    y_c0: f32,
    w_limit: f32,
    inv_w_limit: f32,
    w_rate: f32,
    w_back_limit: f32,
    w_back_rate: f32,
    inv_w_back_limit: f32,
    inv_w_back_rate: f32,
    alpha_a: f32,
    alpha_b: f32,
    c0_a: f32,
    c0_b: f32,
    c1_a: f32,
    c1_b: f32,
    eta: f32,
    v_max: f32,
    // Pads the uniform to a multiple of 16 bytes.
    _pad: f32,
}

// Per sub-batch control (src/eval/gpu/layout.rs `Control`; not in kernel.rs).
struct Control {
    // Trajectories in this sub-batch.
    count: u32,
    // Steps per dispatch K (< 65 535).
    chunk: u32,
    // 0 at run time. XOR-ed into the bits of each Kahan sum, so the shader compiler cannot
    // prove (s + y) - s == y and fold the compensation away.
    guard: u32,
    _pad: u32,
}

// kernel.rs `Lane<f32>`: parameters of one corner's design.
struct Lane {
    ks: f32,
    damping: f32,
    y_k0: f32,
    voltage: f32,
    gain: f32,
    blend: f32,
}

// kernel.rs `WkSection<f32>`: one section of the discrete ISO 2631-1 Wk cascade.
struct WkSection {
    d1: f32,
    a2: f32,
    a3: f32,
    m0: f32,
    m1: f32,
    m2: f32,
}

// kernel.rs `Weighting<f32>`: the cascade for one grid's step.
struct Weighting {
    sections: array<WkSection, 4>,
}

// kernel.rs `WkState<f32>`: the cascade's integrator states (ic1, ic2) per section.
struct WkState {
    ic: array<array<f32, 2>, 4>,
}

// One trajectory (src/eval/gpu/layout.rs `Trajectory`): the Wk cascade and grid of its speed
// (block.rs `Grid`).
struct Trajectory {
    wk: Weighting,
    // Step h, s.
    h: f32,
    // Warm-up plus measured steps.
    total: u32,
    // Warm-up steps.
    warm: u32,
    // Steps per control sample (block.rs `Grid::control_steps`).
    control_steps: u32,
}

// One corner of a trajectory (src/eval/gpu/layout.rs `Corner`): its design and where its road
// is.
struct Corner {
    lane: Lane,
    // Index of z_r(0) under this corner in `road`; z_r at t = k h / 2 is road[road + k],
    // k = 0..=2 total.
    road: u32,
}

// kernel.rs `RigidBody<f32>`: the body the corners carry (the quarter car's shader never reads
// it). Per corner, so that a full car is four corners on the same struct.
struct RigidBody {
    mobility: array<array<f32, CORNERS>, CORNERS>,
    corner_mass: array<f32, CORNERS>,
    heave: array<f32, CORNERS>,
    pitch: array<f32, CORNERS>,
    seat: array<f32, CORNERS>,
}

// kernel.rs `State<f32>`.
struct State {
    zs: f32,
    vs: f32,
    zu: f32,
    vu: f32,
    y: f32,
    w: f32,
    coil: f32,
    // The controller's held command v (V): no rate, changed only by `sampled`.
    command: f32,
}

// kernel.rs `Rates<f32>`.
struct Rates {
    d: State,
    slip: f32,
    sprung_force: f32,
    tyre_load: f32,
}

// block.rs `Accumulator<f32>`: compensated sums [sum, compensation].
struct Accumulator {
    sprung: array<f32, 2>,
    weighted: array<f32, 2>,
    tyre: array<f32, 2>,
    travel: array<f32, 2>,
    peak: f32,
    lift: f32,
}

// What persists of one corner between dispatches (src/eval/gpu/layout.rs `Track`): the state,
// the sums and the steps done.
struct Track {
    state: State,
    acc: Accumulator,
    part: Partial,
    wk_state: WkState,
    steps: u32,
    _pad: u32,
}

// block.rs `MotionSums<f32>`: the body's sums (heave, pitch, the seat's Wk-weighted
// acceleration), kept between dispatches like a corner's.
struct MotionSums {
    acc: array<array<f32, 2>, 3>,
    part: array<f32, 3>,
    wk_state: WkState,
}

// Each corner's shared parameters (kernel.rs `Shared` per corner: the half car's corners
// differ in mass and tyre).
@group(0) @binding(0) var<uniform> sh: array<Shared, CORNERS>;
@group(0) @binding(1) var<uniform> ctl: Control;
@group(0) @binding(2) var<storage, read> trajectories: array<Trajectory>;
@group(0) @binding(3) var<storage, read> road: array<f32>;
@group(0) @binding(4) var<storage, read_write> tracks: array<Track>;
@group(0) @binding(5) var<storage, read> corners: array<Corner>;
@group(0) @binding(6) var<storage, read> rigid_body: RigidBody;
// The body's sums, one per trajectory (with a rigid body only).
@group(0) @binding(7) var<storage, read_write> motions: array<MotionSums>;

const SIXTH: f32 = 1.0 / 6.0;
// log2(e): e^x = 2^(x log2 e).
const LOG2_E: f32 = 1.4426950408889634;

// ---------------------------------------------------------------------------------------------
// Accurate tanh and atanh for x >= 0, for the back branch of the exact w flow (β > γ only).
// WGSL lets drivers compute these loosely (lavapipe uses (e^2x - 1) / (e^2x + 1), whose
// relative error grows like 1e-7 / x for small x), while the CPU reference calls libm; so they
// are spelled out here: a Taylor series below 0.25 (relative error < 1e-8), the exp / log form
// above, where it loses nothing.

fn tanh_pos(x: f32) -> f32 {
    if (x < 0.25) {
        let x2 = x * x;
        return x + x * x2 * (-1.0 / 3.0 + x2 * (2.0 / 15.0 + x2 * (-17.0 / 315.0 + x2 * (62.0 / 2835.0))));
    }
    // tanh(10) rounds to 1 in f32; the clamp keeps exp away from underflow.
    let e = exp(-2.0 * min(x, 10.0));
    return (1.0 - e) / (1.0 + e);
}

fn atanh_pos(x: f32) -> f32 {
    if (x < 0.25) {
        let x2 = x * x;
        return x + x * x2 * (1.0 / 3.0 + x2 * (1.0 / 5.0 + x2 * (1.0 / 7.0 + x2 * (1.0 / 9.0 + x2 * (1.0 / 11.0)))));
    }
    return 0.5 * log((1.0 + x) / (1.0 - x));
}

// ---------------------------------------------------------------------------------------------
// kernel.rs

// Linear model (paper eq. 1-2).
fn rates_linear(sh: Shared, ln: Lane, s: State, zr: f32) -> Rates {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let spring_damper = ln.ks * x + ln.damping * xd;
    let tyre = sh.tyre_stiffness * (s.zu - zr);
    return Rates(
        State(
            s.vs,
            spring_damper * -sh.inv_sprung_mass,
            s.vu,
            (spring_damper - tyre) * sh.inv_unsprung_mass,
            0.0,
            0.0,
            0.0,
            0.0,
        ),
        0.0,
        -spring_damper,
        tyre,
    );
}

// kernel.rs `Coefficients`: of ẏ = y_alpha w + y_c0 ẋ + y_k0 (x - y) and F = c1 ẏ + k1 x.
struct Coefficients {
    y_alpha: f32,
    y_c0: f32,
    y_k0: f32,
    c1: f32,
}

// `Coefficients::fixed`: the paper's fixed damper.
fn coefficients_fixed(sh: Shared, ln: Lane) -> Coefficients {
    return Coefficients(sh.y_alpha, sh.y_c0, ln.y_k0, ln.damping);
}

// `Coefficients::spencer`: Spencer's damper at coil state `coil` (divisions, as kernel.rs).
fn coefficients_spencer(sh: Shared, ln: Lane, coil: f32) -> Coefficients {
    let alpha = sh.alpha_b * coil + sh.alpha_a;
    let c0 = sh.c0_b * coil + sh.c0_a;
    let c1 = sh.c1_b * coil + sh.c1_a;
    let sum = c0 + c1;
    return Coefficients(alpha / sum, c0 / sum, ln.y_k0 / sum, ln.damping * c1);
}

// kernel.rs `producible`: whether a force along `demand` opposes the stroke rate.
fn producible(demand: f32, xd: f32) -> bool {
    return 0.0 < demand * xd;
}

// kernel.rs `on_off`.
fn on_off(sh: Shared, demand: f32, xd: f32) -> f32 {
    return select(0.0, sh.v_max, producible(demand, xd));
}

// kernel.rs `continuous`.
fn continuous(sh: Shared, ln: Lane, demand: f32, xd: f32) -> f32 {
    let v = min(ln.gain * abs(demand), sh.v_max);
    return select(0.0, v, producible(demand, xd));
}

// kernel.rs `command` of the pipeline's law: the command voltage v (V).
fn command(sh: Shared, ln: Lane, s: State) -> f32 {
    let xd = s.vs - s.vu;
    if (LAW == 1u) {
        return min(max(ln.voltage, 0.0), sh.v_max);
    }
    if (LAW == 2u) {
        return on_off(sh, s.vs, xd);
    }
    if (LAW == 3u) {
        return continuous(sh, ln, s.vs, xd);
    }
    if (LAW == 4u) {
        return on_off(sh, -s.vu, xd);
    }
    let demand = ln.blend * s.vs - (1.0 - ln.blend) * s.vu;
    return continuous(sh, ln, demand, xd);
}

// `Damper::field`: the coefficients and the coil rate η (v - u_c) toward the held command.
struct Field {
    k: Coefficients,
    coil_rate: f32,
}

fn field(sh: Shared, ln: Lane, s: State) -> Field {
    if (LAW == 0u) {
        return Field(coefficients_fixed(sh, ln), 0.0);
    }
    return Field(coefficients_spencer(sh, ln, s.coil), sh.eta * (s.command - s.coil));
}

// `Damper::settle`: the coil and the held command at the command.
fn settle(sh: Shared, ln: Lane, s: State) -> State {
    var out = s;
    if (LAW != 0u) {
        out.command = command(sh, ln, s);
        out.coil = out.command;
    }
    return out;
}

// kernel.rs `sampled`: the controller's sample at the start of step n (global), every
// `control_steps` steps; the command is held in between. Absent for the fixed damper.
fn sampled(sh: Shared, ln: Lane, s: State, n: u32, control_steps: u32) -> State {
    var out = s;
    if (LAW != 0u && n % control_steps == 0u) {
        out.command = command(sh, ln, s);
    }
    return out;
}

// kernel.rs returns the tuple (ẏ, u, F).
struct Damper {
    yd: f32,
    u: f32,
    force: f32,
}

// The MR damper's internal rates for stroke x, ẋ; F = c1 ẏ + k1 x.
fn damper_rates(sh: Shared, k: Coefficients, x: f32, xd: f32, y: f32, w: f32) -> Damper {
    let yd = k.y_alpha * w + (k.y_c0 * xd + k.y_k0 * (x - y));
    let u = xd - yd;
    return Damper(yd, u, k.c1 * yd + sh.k1 * x);
}

// ẇ = -γ|u| w|w| - β u w² + A u (n = 2), as (-γ |u w| - β u w) w + A u.
fn w_rate(sh: Shared, u: f32, w: f32) -> f32 {
    let uw = u * w;
    let shrink = -sh.gamma * abs(uw) + -sh.beta * uw;
    return shrink * w + sh.a * u;
}

// MR model: spring k_s in parallel with the modified Bouc-Wen damper.
fn rates_mr(sh: Shared, ln: Lane, s: State, zr: f32) -> Rates {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let fld = field(sh, ln, s);
    let dmp = damper_rates(sh, fld.k, x, xd, s.y, s.w);
    let suspension = ln.ks * x + dmp.force;
    let tyre = sh.tyre_stiffness * (s.zu - zr);
    return Rates(
        State(
            s.vs,
            suspension * -sh.inv_sprung_mass,
            s.vu,
            (suspension - tyre) * sh.inv_unsprung_mass,
            dmp.yd,
            w_rate(sh, dmp.u, s.w),
            fld.coil_rate,
            0.0,
        ),
        dmp.u,
        -suspension,
        tyre,
    );
}

// Exact w after a slip rate · dt (m) from w0 (the Riccati flow; see kernel.rs): from t0 = w/a
// where the tanh branch starts, w = a (t0 (1 + e) + m) / (1 + e + t0 m), e = e^{-2kσ},
// m = sgn(ds) (1 - e). kernel.rs computes 2^x with its own branch-free `exp2_nonpos`; here the
// driver's exp2.
fn advance_w(sh: Shared, w0: f32, rate: f32, dt: f32) -> f32 {
    let per_slip = -2.0 * LOG2_E * sh.w_rate;
    let back = rate * w0 < 0.0;
    // w_start is w where the back branch hands over to the tanh branch, `decay` the power of 2
    // of e for the slip left for that.
    var w_start: f32;
    var decay: f32;
    if (BACK_TANH) {
        let dir = select(1.0, -1.0, rate < 0.0);
        let sigma = abs(rate) * dt;
        let t0 = min(dir * w0 * sh.inv_w_back_limit, 0.0);
        let sigma0 = atanh_pos(-t0) * sh.inv_w_back_rate;
        let tb = tanh_pos(sh.w_back_rate * min(sigma, sigma0));
        let v_back = sh.w_back_limit * (t0 + tb) / (t0 * tb + 1.0);
        let rest = max(sigma - sigma0, 0.0);
        w_start = select(w0, dir * v_back, back);
        decay = rest * per_slip;
    } else {
        let forward = abs(rate) * (per_slip * dt);
        // Linear: |w| falls at rate A and reaches 0 after a slip |w0| / A.
        let dir = select(1.0, -1.0, rate < 0.0);
        let sigma = abs(rate) * dt;
        let v0 = dir * w0;
        let v_start = min(sh.a * sigma + v0, 0.0);
        let rest = max(v0 * sh.inv_a + sigma, 0.0);
        w_start = select(w0, dir * v_start, back);
        decay = select(forward, rest * per_slip, back);
    }
    // kernel.rs `copy_sign(rate)`: the sign of the slip, on 1 - e and on a (1 - e).
    let t0 = w_start * sh.inv_w_limit;
    let e = exp2(decay);
    let one_plus = 1.0 + e;
    let one_minus = 1.0 - e;
    let signed = select(one_minus, -one_minus, rate < 0.0);
    let a_minus = -sh.w_limit * e + sh.w_limit;
    let a_signed = select(a_minus, -a_minus, rate < 0.0);
    return (w_start * one_plus + a_signed) / (t0 * signed + one_plus);
}

// Exact w over a step whose slip is rate · dt and whose slip rate goes from u_start to u_end,
// through the reversal if the slip reverses inside the step.
fn advance_w_reversing(sh: Shared, w0: f32, rate: f32, dt: f32, u_start: f32, u_end: f32, h: f32) -> f32 {
    var first = 0.0;
    if (u_start * u_end < 0.0) {
        let frac = u_start / (u_start - u_end);
        first = (0.5 * h) * u_start * frac;
    }
    return advance_w(sh, short_slip(sh, w0, first), rate - first / dt, dt);
}

// w after a short slip ds from w0, to second order (the leg before a reversal); b does not
// enter where ds or w0 is 0, so "agree" is ds w0 >= 0.
fn short_slip(sh: Shared, w0: f32, ds: f32) -> f32 {
    let b = select(sh.beta + sh.gamma, sh.beta - sh.gamma, ds * w0 < 0.0);
    let g = sh.a - b * w0 * w0;
    return (g * ds) * (1.0 - b * w0 * ds) + w0;
}

// A state advanced by `h` times the rates; the held command is carried, and the fixed
// damper's coil left alone.
fn euler(s: State, d: State, h: f32) -> State {
    var coil = s.coil;
    if (LAW != 0u) {
        coil = d.coil * h + s.coil;
    }
    return State(
        d.zs * h + s.zs,
        d.vs * h + s.vs,
        d.zu * h + s.zu,
        d.vu * h + s.vu,
        d.y * h + s.y,
        d.w * h + s.w,
        coil,
        s.command,
    );
}

// k1 + 2 (k2 + k3) + k4 of one rate: six times the RK4 mean.
fn rk4_sum(k1: f32, k2: f32, k3: f32, k4: f32) -> f32 {
    return (k2 + k3) * 2.0 + (k1 + k4);
}

// Six times the RK4 mean of the stage rates (the coil's only with a coil; the command has no
// rate).
fn combine(k1: State, k2: State, k3: State, k4: State) -> State {
    var coil = 0.0;
    if (LAW != 0u) {
        coil = rk4_sum(k1.coil, k2.coil, k3.coil, k4.coil);
    }
    return State(
        rk4_sum(k1.zs, k2.zs, k3.zs, k4.zs),
        rk4_sum(k1.vs, k2.vs, k3.vs, k4.vs),
        rk4_sum(k1.zu, k2.zu, k3.zu, k4.zu),
        rk4_sum(k1.vu, k2.vu, k3.vu, k4.vu),
        rk4_sum(k1.y, k2.y, k3.y, k4.y),
        rk4_sum(k1.w, k2.w, k3.w, k4.w),
        coil,
        0.0,
    );
}

// `Stepper::step` returns every corner's new state and rates at the step's start node.
struct Step {
    next: array<State, CORNERS>,
    r: array<Rates, CORNERS>,
}

// `Stepper::rates` of the pipeline's stepper, for one corner as a quarter car.
fn rates(sh: Shared, ln: Lane, s: State, zr: f32) -> Rates {
    if (STEPPER == 0u) {
        return rates_linear(sh, ln, s, zr);
    }
    return rates_mr(sh, ln, s, zr);
}

// Σ_j a_j b_j over the corners.
fn dot_corners(a: array<f32, CORNERS>, b: array<f32, CORNERS>) -> f32 {
    var sum = 0.0;
    #per_corner sum = a[#c] * b[#c] + sum;
    return sum;
}

// kernel.rs `RigidBody::couple`: z̈_bi = Σ_j c_ij f_j from the corners' upward forces f_j;
// J1's force is m_i z̈_bi.
fn couple(body: RigidBody, r: array<Rates, CORNERS>) -> array<Rates, CORNERS> {
    var force: array<f32, CORNERS>;
    #per_corner force[#c] = r[#c].sprung_force;
    var out = r;
    #per_corner out[#c].d.vs = dot_corners(body.mobility[#c], force);
    #per_corner out[#c].sprung_force = body.corner_mass[#c] * out[#c].d.vs;
    return out;
}

// kernel.rs `Motion`: the body's own accelerations at a node.
struct Motion {
    heave: f32,
    pitch: f32,
    seat: f32,
}

// kernel.rs `RigidBody::motion`: heave, pitch and the seat from the body's accelerations above
// the corners (the body is rigid).
fn motion(body: RigidBody, r: array<Rates, CORNERS>) -> Motion {
    var acc: array<f32, CORNERS>;
    #per_corner acc[#c] = r[#c].d.vs;
    return Motion(dot_corners(body.heave, acc), dot_corners(body.pitch, acc), dot_corners(body.seat, acc));
}

// kernel.rs `corner_rates`: every corner's rates at states `s` on road heights `zr`, coupled
// through the body.
fn corner_rates(body: RigidBody, ln: array<Lane, CORNERS>, s: array<State, CORNERS>, zr: array<f32, CORNERS>) -> array<Rates, CORNERS> {
    var r: array<Rates, CORNERS>;
    #per_corner r[#c] = rates(sh[#c], ln[#c], s[#c], zr[#c]);
    if (RIGID_BODY) {
        r = couple(body, r);
    }
    return r;
}

// kernel.rs `node`: every corner's road height at node k of a step (0 start, 1 middle, 2 end).
fn node(zr: array<array<f32, 3>, CORNERS>, k: u32) -> array<f32, CORNERS> {
    var out: array<f32, CORNERS>;
    #per_corner out[#c] = zr[#c][k];
    return out;
}

// Classic RK4 (LinearRk4, MrRk4), every corner at once.
fn rk4(body: RigidBody, ln: array<Lane, CORNERS>, s: array<State, CORNERS>, zr: array<array<f32, 3>, CORNERS>, h: f32) -> Step {
    let half = h * 0.5;
    let r1 = corner_rates(body, ln, s, node(zr, 0u));
    var p2: array<State, CORNERS>;
    #per_corner p2[#c] = euler(s[#c], r1[#c].d, half);
    let r2 = corner_rates(body, ln, p2, node(zr, 1u));
    var p3: array<State, CORNERS>;
    #per_corner p3[#c] = euler(s[#c], r2[#c].d, half);
    let r3 = corner_rates(body, ln, p3, node(zr, 1u));
    var p4: array<State, CORNERS>;
    #per_corner p4[#c] = euler(s[#c], r3[#c].d, h);
    let r4 = corner_rates(body, ln, p4, node(zr, 2u));
    var next: array<State, CORNERS>;
    #per_corner next[#c] = euler(s[#c], combine(r1[#c].d, r2[#c].d, r3[#c].d, r4[#c].d), h * SIXTH);
    return Step(next, r1);
}

// kernel.rs `exact_w_stage`: the RK4 predictor, with w exact for the slip it reaches.
fn exact_w_stage(sh: Shared, s: State, r: Rates, dt: f32) -> State {
    var p = euler(s, r.d, dt);
    p.w = advance_w(sh, s.w, r.slip, dt);
    return p;
}

// One corner's end of an exact-w step: the RK4 mean of the mechanical states and the slip, w
// exact for that slip through any reversal.
fn exact_w_next(sh: Shared, s: State, r1: Rates, r2: Rates, r3: Rates, r4: Rates, sixth: f32, h: f32) -> State {
    let slip = rk4_sum(r1.slip, r2.slip, r3.slip, r4.slip);
    var next = euler(s, combine(r1.d, r2.d, r3.d, r4.d), sixth);
    next.w = advance_w_reversing(sh, s.w, slip, sixth, r1.slip, r4.slip, h);
    return next;
}

// RK4 of the MR model in the mechanical states and the slip, w exact (MrExactW), every corner
// at once.
fn exact_w(body: RigidBody, ln: array<Lane, CORNERS>, s: array<State, CORNERS>, zr: array<array<f32, 3>, CORNERS>, h: f32) -> Step {
    let half = h * 0.5;
    let r1 = corner_rates(body, ln, s, node(zr, 0u));
    var p2: array<State, CORNERS>;
    #per_corner p2[#c] = exact_w_stage(sh[#c], s[#c], r1[#c], half);
    let r2 = corner_rates(body, ln, p2, node(zr, 1u));
    var p3: array<State, CORNERS>;
    #per_corner p3[#c] = exact_w_stage(sh[#c], s[#c], r2[#c], half);
    let r3 = corner_rates(body, ln, p3, node(zr, 1u));
    var p4: array<State, CORNERS>;
    #per_corner p4[#c] = exact_w_stage(sh[#c], s[#c], r3[#c], h);
    let r4 = corner_rates(body, ln, p4, node(zr, 2u));
    let sixth = h * SIXTH;
    var next: array<State, CORNERS>;
    #per_corner next[#c] = exact_w_next(sh[#c], s[#c], r1[#c], r2[#c], r3[#c], r4[#c], sixth, h);
    return Step(next, r1);
}

// `Stepper::step` of the pipeline's stepper.
fn step(body: RigidBody, ln: array<Lane, CORNERS>, s: array<State, CORNERS>, zr: array<array<f32, 3>, CORNERS>, h: f32) -> Step {
    if (STEPPER == 2u) {
        return exact_w(body, ln, s, zr, h);
    }
    return rk4(body, ln, s, zr, h);
}

// One section of kernel.rs `weigh`: its output and its updated states.
struct SectionStep {
    out: f32,
    ic: array<f32, 2>,
}

// The trapezoidal SVF update of one section from states `ic`.
fn wk_section(sec: WkSection, ic: array<f32, 2>, v0: f32) -> SectionStep {
    let v3 = v0 - ic[1];
    let v1 = sec.a2 * v3 + (-sec.d1 * ic[0] + ic[0]);
    let v2 = sec.a3 * v3 + (sec.a2 * ic[0] + ic[1]);
    let next = array<f32, 2>(v1 * 2.0 - ic[0], v2 * 2.0 - ic[1]);
    return SectionStep(sec.m2 * v2 + (sec.m1 * v1 + sec.m0 * v0), next);
}

// kernel.rs `weigh`: one sample through the Wk cascade; returns the weighted sample. Written
// out, not as a loop: llvmpipe cuts a shader's loops after 65 535 iterations in all, and this
// runs inside the step loop.
fn weigh(wk: Weighting, state: ptr<function, WkState>, input: f32) -> f32 {
    let s0 = wk_section(wk.sections[0], (*state).ic[0], input);
    let s1 = wk_section(wk.sections[1], (*state).ic[1], s0.out);
    let s2 = wk_section(wk.sections[2], (*state).ic[2], s1.out);
    let s3 = wk_section(wk.sections[3], (*state).ic[3], s2.out);
    *state = WkState(array<array<f32, 2>, 4>(s0.ic, s1.ic, s2.ic, s3.ic));
    return s3.out;
}

// ---------------------------------------------------------------------------------------------
// block.rs

// `Grid::weight`: trapezoid weight of node n (0 in the warm-up, 1/2 at the measured ends).
fn weight(tr: Trajectory, n: u32) -> f32 {
    if (n < tr.warm) {
        return 0.0;
    }
    if (n == tr.warm || n == tr.total) {
        return 0.5;
    }
    return 1.0;
}

// Hides x from the optimiser (ctl.guard is 0): see `Control::guard`.
fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ ctl.guard);
}

// `kahan`: adds `value` to the compensated sum acc = [sum, compensation].
fn kahan(acc: array<f32, 2>, value: f32) -> array<f32, 2> {
    let y = value - acc[1];
    let t = opaque(acc[0] + y);
    return array<f32, 2>(t, (t - acc[0]) - y);
}

// block.rs `Partial`: plain sums of up to FOLD nodes (kept in the track between dispatches).
struct Partial {
    sprung: f32,
    weighted: f32,
    tyre: f32,
    travel: f32,
    peak: f32,
    lift: f32,
}

// `Partial::add`: adds node rates `r`, the weighted force (read only with WK) and the travel
// with trapezoid weight `wgt` > 0.
fn add(sh: Shared, part: Partial, r: Rates, weighted: f32, travel: f32, wgt: f32) -> Partial {
    var out = part;
    out.sprung = wgt * r.sprung_force * r.sprung_force + part.sprung;
    if (WK) {
        out.weighted = wgt * weighted * weighted + part.weighted;
    }
    out.tyre = wgt * r.tyre_load * r.tyre_load + part.tyre;
    out.travel = wgt * travel * travel + part.travel;
    out.peak = max(part.peak, abs(travel));
    if (r.tyre_load > sh.lift_load) {
        out.lift = part.lift + wgt;
    }
    return out;
}

// `Accumulator::fold`: the part folded into the compensated sums (the caller clears it).
fn fold(acc: Accumulator, part: Partial) -> Accumulator {
    var out = acc;
    out.sprung = kahan(acc.sprung, part.sprung);
    if (WK) {
        out.weighted = kahan(acc.weighted, part.weighted);
    }
    out.tyre = kahan(acc.tyre, part.tyre);
    out.travel = kahan(acc.travel, part.travel);
    out.peak = max(acc.peak, part.peak);
    out.lift = acc.lift + part.lift;
    return out;
}

// block.rs `weighted_force`: the node's Wk-weighted force with WK, else 0.
fn weighted_force(wk: Weighting, state: ptr<function, WkState>, force: f32) -> f32 {
    if (WK) {
        return weigh(wk, state, force);
    }
    return 0.0;
}

// `at_rest`: z_s = z_u = z_r(0), x = y = w = 0, velocities 0, coil and command 0.
fn at_rest(zr0: f32) -> State {
    return State(zr0, 0.0, zr0, 0.0, 0.0, 0.0, 0.0, 0.0);
}

// One corner's share of block.rs `Sums::add`: its Wk-weighted force (with WK), its plain sums
// where the node has trapezoid weight `wgt` > 0, folded into the compensated ones where
// `fold_now`.
fn add_corner(sh: Shared, wk: Weighting, track: Track, s: State, r: Rates, wgt: f32, fold_now: bool) -> Track {
    var out = track;
    var wk_state = track.wk_state;
    let weighted = weighted_force(wk, &wk_state, r.sprung_force);
    out.wk_state = wk_state;
    if (wgt > 0.0) {
        out.part = add(sh, out.part, r, weighted, s.zs - s.zu, wgt);
    }
    if (fold_now) {
        out.acc = fold(out.acc, out.part);
        out.part = Partial();
    }
    return out;
}

// The body's share of block.rs `Sums::add` (`MotionSums::add`, `MotionSums::fold`): its heave,
// pitch and the seat's Wk-weighted acceleration, summed like a corner's.
fn add_body(body: RigidBody, wk: Weighting, sums: MotionSums, r: array<Rates, CORNERS>, wgt: f32, fold_now: bool) -> MotionSums {
    var out = sums;
    let m = motion(body, r);
    var wk_state = sums.wk_state;
    let seat = weighted_force(wk, &wk_state, m.seat);
    out.wk_state = wk_state;
    if (wgt > 0.0) {
        out.part[0] = wgt * m.heave * m.heave + out.part[0];
        out.part[1] = wgt * m.pitch * m.pitch + out.part[1];
        if (WK) {
            out.part[2] = wgt * seat * seat + out.part[2];
        }
    }
    if (fold_now) {
        out.acc[0] = kahan(out.acc[0], out.part[0]);
        out.acc[1] = kahan(out.acc[1], out.part[1]);
        if (WK) {
            out.acc[2] = kahan(out.acc[2], out.part[2]);
        }
        out.part = array<f32, 3>();
    }
    return out;
}

// block.rs `Sums`: each corner's track (its state is the loop's until the dispatch ends) and
// the body's sums.
struct Sums {
    tracks: array<Track, CORNERS>,
    motion: MotionSums,
}

// block.rs `Sums::add`: a node's metrics, each corner's, then the body's where the corners
// carry one.
fn add_node(body: RigidBody, sums: Sums, wk: Weighting, s: array<State, CORNERS>, r: array<Rates, CORNERS>, wgt: f32, fold_now: bool) -> Sums {
    var out = sums;
    #per_corner out.tracks[#c] = add_corner(sh[#c], wk, sums.tracks[#c], s[#c], r[#c], wgt, fold_now);
    if (RIGID_BODY) {
        out.motion = add_body(body, wk, sums.motion, r, wgt, fold_now);
    }
    return out;
}

// `integrate_block` for one trajectory, resumable: steps n = steps..min(steps + K, total),
// then, once the last step is done, the final node with weight 1/2.
@compute @workgroup_size(WG)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= ctl.count) {
        return;
    }
    let tr = trajectories[i];
    // Read once a dispatch: a storage read in the step loop is a masked gather on llvmpipe.
    let body = rigid_body;
    let first = CORNERS * i;
    // Zero at rest: the host clears every track and body before the first dispatch.
    var sums: Sums;
    #per_corner sums.tracks[#c] = tracks[first + #c];
    let start = sums.tracks[0].steps;
    if (start >= tr.total) {
        return;
    }
    if (RIGID_BODY) {
        sums.motion = motions[i];
    }
    let end = start + min(ctl.chunk, tr.total - start);
    let h = tr.h;
    var ln: array<Lane, CORNERS>;
    #per_corner ln[#c] = corners[first + #c].lane;
    var base: array<u32, CORNERS>;
    #per_corner base[#c] = corners[first + #c].road;
    var st: array<State, CORNERS>;
    #per_corner st[#c] = sums.tracks[#c].state;
    if (start == 0u) {
        #per_corner st[#c] = settle(sh[#c], ln[#c], at_rest(road[base[#c]]));
    }
    var n = start;
    // Each step's end sample is the next step's start: read it once.
    var zr_start: array<f32, CORNERS>;
    #per_corner zr_start[#c] = road[base[#c] + 2u * n];
    loop {
        if (n >= end) {
            break;
        }
        var zr: array<array<f32, 3>, CORNERS>;
        #per_corner zr[#c] = array<f32, 3>(zr_start[#c], road[base[#c] + 2u * n + 1u], road[base[#c] + 2u * n + 2u]);
        #per_corner zr_start[#c] = zr[#c][2];
        let wgt = weight(tr, n);
        var s: array<State, CORNERS>;
        #per_corner s[#c] = sampled(sh[#c], ln[#c], st[#c], n, tr.control_steps);
        let next = step(body, ln, s, zr, h);
        sums = add_node(body, sums, tr.wk, s, next.r, wgt, n % FOLD == FOLD - 1u);
        st = next.next;
        n = n + 1u;
    }
    if (n == tr.total) {
        sums = add_node(body, sums, tr.wk, st, corner_rates(body, ln, st, zr_start), 0.5, true);
    }
    #per_corner sums.tracks[#c].state = st[#c];
    #per_corner sums.tracks[#c].steps = n;
    #per_corner tracks[first + #c] = sums.tracks[#c];
    if (RIGID_BODY) {
        motions[i] = sums.motion;
    }
}
