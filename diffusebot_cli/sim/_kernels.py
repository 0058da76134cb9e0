"""Taichi fields and kernels of the MLS-MPM solver (imported only after ``ti.init``).

The layout follows the paper's simulator (SoftZoo / DiffTaichi style MLS-MPM) with two choices made
for compile time and memory on a laptop CPU:

* every per-substep quantity lives in a slot ``s`` of a buffer holding one frame
  (``substeps + 1`` particle slots, ``substeps`` grid slots), so the reverse pass of a frame needs
  no recomputation of the grid and memory does not grow with the horizon;
* the grid is a flat array addressed with runtime dimensions, so one compiled kernel set serves
  every task's box-shaped grid (and the offline cache is hit across tasks).

A substep is one kernel launch forward (``substep``: clear the slot's grid, stress, scatter, grid
update, gather) and two backward (``grid_op.grad``, Taichi's adjoint of the grid update alone,
and ``particle_adjoint``), because on a few thousand particles launching a kernel costs about as
much as running one of its loops. On the CPU each loop is serial (``Kernels.serial``): Taichi's
parallel loop costs ~80 us to dispatch on the project's 2-core VM even with one thread, more than
a loop's work on such a robot, so a substep is one serial task. Each loop's body is a ``ti.func``
of one particle or node, so the tests can build the separate kernels whose Taichi autodiff the
hand-written adjoints are checked against; only ``grid_op`` goes through Taichi's reverse mode in
the product, whose compile time grows super-linearly with kernel size.
"""


import taichi as ti

from diffusebot_cli.sim.constants import MAX_BOXES, MAX_GROUPS, WALL_NODES


@ti.func
def _weights(fx):
    # quadratic B-spline weights (MLS-MPM, Hu et al. 2018 Eq. 4 with the quadratic kernel)
    return [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]


@ti.func
def _weight_grads(fx):
    # d/dfx of each of the three weights above
    return [fx - 1.5, -2.0 * (fx - 1.0), fx - 0.5]


@ti.func
def _stencil_node(w: ti.template(), base, dims, i: ti.template(), j: ti.template(), k: ti.template()):
    """The weight and flat grid index of stencil node (i, j, k) around a particle's ``base`` cell."""
    weight = w[i][0] * w[j][1] * w[k][2]
    return weight, ((base[0] + i) * dims[1] + base[1] + j) * dims[2] + base[2] + k


@ti.func
def _stencil_weight_grad(w: ti.template(), dw: ti.template(), i: ti.template(), j: ti.template(), k: ti.template()):
    """d weight_ijk / d fx: the product rule over the three axes' weights."""
    return ti.Vector([dw[i][0] * w[j][1] * w[k][2], w[i][0] * dw[j][1] * w[k][2], w[i][0] * w[j][1] * dw[k][2]])


@ti.func
def _coulomb(v, n, mu):
    """Project a grid velocity against a contact normal with Coulomb friction (SoftZoo's rule)."""
    vn = v.dot(n)
    out = v
    if vn < 0:
        vt = v - vn * n
        vt_norm = ti.sqrt(vt.dot(vt) + 1e-20)
        # |v_t| shrinks by mu * |v_n|; sticks when friction can absorb all tangential motion
        out = vt * ti.max(0.0, 1.0 + mu * vn / vt_norm)
    return out


@ti.data_oriented
class Kernels:
    """Fixed-capacity fields plus the substep kernels; one instance per capacity bucket."""

    def __init__(self, n_cap: int, g_cap: int, substeps: int, serial: bool | None = None):
        self.n_cap, self.g_cap, self.substeps = n_cap, g_cap, substeps
        # On the CPU (``serial`` None) every loop runs serially, scatters with plain adds: a
        # parallel loop costs ~80 us to dispatch here, whatever the thread count, more than most of
        # a substep's loops take on a robot of a few thousand particles (docs/simulator.md). On a
        # GPU they run in parallel, and the scatters' += are atomic adds.
        self.serial = ti.lang.impl.current_cfg().arch == ti.cpu if serial is None else serial
        S = substeps
        vec = lambda shape: ti.Vector.field(3, float, shape=shape, needs_grad=True)  # noqa: E731
        mat = lambda shape: ti.Matrix.field(3, 3, float, shape=shape, needs_grad=True)  # noqa: E731
        self.x, self.v = vec((S + 1, n_cap)), vec((S + 1, n_cap))
        self.C, self.F = mat((S + 1, n_cap)), mat((S + 1, n_cap))
        self.affine = mat((S, n_cap))
        self.grid_v_in = vec((S, g_cap))
        self.grid_m = ti.field(float, shape=(S, g_cap), needs_grad=True)
        self.grid_v_out = vec((S, g_cap))
        # mass of each node that touches the ground, each particle's weighted by its contact (``p2g``)
        self.grid_contact = ti.field(float, shape=(S, g_cap), needs_grad=True)
        self.act = ti.field(float, shape=MAX_GROUPS, needs_grad=True)
        # per-particle material, differentiable for design optimisation (baseline representations)
        self.mass = ti.field(float, shape=n_cap, needs_grad=True)
        self.mu = ti.field(float, shape=n_cap, needs_grad=True)
        self.lam = ti.field(float, shape=n_cap, needs_grad=True)
        # weight of each actuator group in a particle's muscle (one-hot for a robotized robot)
        self.act_w = ti.Vector.field(MAX_GROUPS, float, shape=n_cap, needs_grad=True)
        # d loss / d a_p(t) of each particle over a frame's substeps (see ``stress_particle_adjoint``)
        self.act_dot = ti.field(float, shape=n_cap)
        self.glued = ti.field(ti.i32, shape=n_cap)
        self.fibre = ti.Vector.field(3, float, shape=n_cap)
        # scene constants
        self.origin = ti.Vector.field(3, float, shape=())
        self.dims = ti.Vector.field(3, ti.i32, shape=())
        self.gravity = ti.Vector.field(3, float, shape=())
        self.box_c = ti.Vector.field(3, float, shape=MAX_BOXES)
        self.box_h = ti.Vector.field(3, float, shape=MAX_BOXES)
        self.n_box = ti.field(ti.i32, shape=())
        # scalars: dx, dt, p_vol, friction, strength; the ground's node row and height, and half
        # a particle spacing (a resting particle's centre is that far above the ground)
        self.dx = ti.field(float, shape=())
        self.dt = ti.field(float, shape=())
        self.p_vol = ti.field(float, shape=())
        self.friction = ti.field(float, shape=())
        self.strength = ti.field(float, shape=())
        self.ground_j = ti.field(ti.i32, shape=())
        self.ground_y = ti.field(float, shape=())
        self.half_spacing = ti.field(float, shape=())
        self.m_eps = ti.field(float, shape=())

    # ---------------------------------------------------------------- host <-> fields
    @ti.kernel
    def _load(self, x: ti.template(), v: ti.template(), C: ti.template(), F: ti.template(), s: ti.i32, n: ti.i32,
              st: ti.types.ndarray()):
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            for d in ti.static(range(3)):
                x[s, p][d] = st[p, d]
                v[s, p][d] = st[p, 3 + d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                C[s, p][a, b] = st[p, 6 + 3 * a + b]
                F[s, p][a, b] = st[p, 15 + 3 * a + b]

    @ti.kernel
    def _store(self, x: ti.template(), v: ti.template(), C: ti.template(), F: ti.template(), s: ti.i32, n: ti.i32,
               st: ti.types.ndarray()):
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            for d in ti.static(range(3)):
                st[p, d] = x[s, p][d]
                st[p, 3 + d] = v[s, p][d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                st[p, 6 + 3 * a + b] = C[s, p][a, b]
                st[p, 15 + 3 * a + b] = F[s, p][a, b]

    # the packed (N, STATE_DIM) state of slot s, and its gradient, to and from the fields
    def load_state(self, s: int, n: int, st) -> None:
        self._load(self.x, self.v, self.C, self.F, s, n, st)

    def store_state(self, s: int, n: int, st) -> None:
        self._store(self.x, self.v, self.C, self.F, s, n, st)

    def load_state_grad(self, s: int, n: int, st) -> None:
        self._load(self.x.grad, self.v.grad, self.C.grad, self.F.grad, s, n, st)

    def store_state_grad(self, s: int, n: int, st) -> None:
        self._store(self.x.grad, self.v.grad, self.C.grad, self.F.grad, s, n, st)

    @ti.kernel
    def load_materials(
        self,
        n: ti.i32,
        mass: ti.types.ndarray(),
        mu: ti.types.ndarray(),
        lam: ti.types.ndarray(),
        act_w: ti.types.ndarray(),
        glued: ti.types.ndarray(),
        fibre: ti.types.ndarray(),
    ):
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.mass[p] = mass[p]
            self.mu[p] = mu[p]
            self.lam[p] = lam[p]
            for j in ti.static(range(MAX_GROUPS)):
                self.act_w[p][j] = act_w[p, j]
            self.glued[p] = glued[p]
            for d in ti.static(range(3)):
                self.fibre[p][d] = fibre[p, d]

    @ti.kernel
    def store_material_grad(self, n: ti.i32, out: ti.types.ndarray()):
        # columns: mass, mu, lambda, then the weight of each actuator group
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            out[p, 0] = self.mass.grad[p]
            out[p, 1] = self.mu.grad[p]
            out[p, 2] = self.lam.grad[p]
            for j in ti.static(range(MAX_GROUPS)):
                out[p, 3 + j] = self.act_w.grad[p][j]

    @ti.kernel
    def clear_grads(self, n: ti.i32, ncell: ti.i32):
        ti.loop_config(serialize=self.serial)
        for s, p in ti.ndrange(self.substeps + 1, n):
            self.x.grad[s, p] = ti.Vector.zero(float, 3)
            self.v.grad[s, p] = ti.Vector.zero(float, 3)
            self.C.grad[s, p] = ti.Matrix.zero(float, 3, 3)
            self.F.grad[s, p] = ti.Matrix.zero(float, 3, 3)
        ti.loop_config(serialize=self.serial)
        for s, p in ti.ndrange(self.substeps, n):
            self.affine.grad[s, p] = ti.Matrix.zero(float, 3, 3)
        ti.loop_config(serialize=self.serial)
        for s, i in ti.ndrange(self.substeps, ncell):
            self.grid_v_in.grad[s, i] = ti.Vector.zero(float, 3)
            self.grid_m.grad[s, i] = 0.0
            self.grid_contact.grad[s, i] = 0.0
            self.grid_v_out.grad[s, i] = ti.Vector.zero(float, 3)
        ti.loop_config(serialize=self.serial)
        for a in range(MAX_GROUPS):
            self.act.grad[a] = 0.0
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.mass.grad[p] = 0.0
            self.mu.grad[p] = 0.0
            self.lam.grad[p] = 0.0
            self.act_w.grad[p] = ti.Vector.zero(float, MAX_GROUPS)
            self.act_dot[p] = 0.0

    # ---------------------------------------------------------------- one substep
    @ti.func
    def _base(self, xp):
        X = (xp - self.origin[None]) / self.dx[None]
        base = ti.cast(X - 0.5, ti.i32)
        # particles that left the grid are reported by the host; clamping keeps memory access valid
        base = ti.max(ti.min(base, self.dims[None] - 3), 0)
        return base, X - ti.cast(base, float)

    @ti.func
    def _touch(self, y):
        """How much a particle touches the ground: 1 up to 0.6 spacings above the plane, falling
        linearly to 0 at 1.1 spacings. A resting particle's centre is half a spacing up: the kink
        of the ramp is kept off it (with the kink there, gradients disagreed with finite differences)."""
        h = self.half_spacing[None]
        return ti.min(1.0, ti.max(0.0, (self.ground_y[None] + 2.2 * h - y) / h))

    @ti.func
    def stress_particle(self, s, p):
        inv_dx = 1.0 / self.dx[None]
        F = self.F[s, p]
        J = ti.max(F.determinant(), 1e-6)
        I = ti.Matrix.identity(float, 3)
        # neo-Hookean Kirchhoff stress tau = mu (F F^T - I) + lambda log(J) I
        tau = self.mu[p] * (F @ F.transpose() - I) + self.lam[p] * ti.log(J) * I
        # SoftZoo muscle: tau += s a(t) (F d)(F d)^T along the fibre d, with a particle's
        # actuation a(t) = sum_j w_pj a_j(t) over the groups (w one-hot unless designed)
        a = 0.0
        for j in ti.static(range(MAX_GROUPS)):
            a += self.act_w[p][j] * self.act[j]
        Fd = F @ self.fibre[p]
        tau += self.strength[None] * a * Fd.outer_product(Fd)
        # MLS-MPM fused force + APIC term (Hu et al. 2018 Eq. 29): -dt V_p 4/dx^2 tau + m_p C_p
        self.affine[s, p] = (-self.dt[None] * self.p_vol[None] * 4.0 * inv_dx * inv_dx) * tau + self.mass[
            p
        ] * self.C[s, p]

    @ti.func
    def p2g_particle(self, s, p):
        dims = self.dims[None]
        dx = self.dx[None]
        base, fx = self._base(self.x[s, p])
        w = _weights(fx)
        aff = self.affine[s, p]
        # m v + A dpos_i with dpos_i = (offset_i - fx) dx, split so the per-node part
        # A offset_i (integer offsets known at compile time) is only additions
        mv = self.mass[p] * self.v[s, p] - dx * (aff @ fx)
        touch = self._touch(self.x[s, p][1])
        for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
            weight, idx = _stencil_node(w, base, dims, i, j, k)
            self.grid_v_in[s, idx] += weight * (mv + dx * (aff @ ti.Vector([i, j, k], float)))
            self.grid_m[s, idx] += weight * self.mass[p]
            self.grid_contact[s, idx] += weight * self.mass[p] * touch

    @ti.func
    def grid_node(self, s, I):
        dims = self.dims[None]
        dt = self.dt[None]
        dx = self.dx[None]
        mu = self.friction[None]
        m = self.grid_m[s, I]
        out = ti.Vector.zero(float, 3)
        # nodes at the far edge of a stencil get masses near float underflow: their velocity is
        # meaningless and d(v/m)/dm = -v/m^2 overflows to inf (NaN gradients in float32)
        if m > self.m_eps[None]:
            i = I // (dims[1] * dims[2])
            j = (I // dims[2]) % dims[1]
            k = I % dims[2]
            v = self.grid_v_in[s, I] / m + dt * self.gravity[None]
            # the ground row acts on a node in proportion to how much of its mass touches the
            # ground, fully from half of it: applied to every node of the row, it caught a
            # falling body a cell above the ground (a node's stencil reaches 1.5 cells); a
            # switch instead of the ramp made scores jump under 1e-6 moves of the particles
            if j <= self.ground_j[None]:
                share = ti.min(1.0, 2.0 * self.grid_contact[s, I] / m)
                v += share * (_coulomb(v, ti.Vector([0.0, 1.0, 0.0]), mu) - v)
            node = self.origin[None] + ti.Vector([i, j, k]) * dx
            for b in ti.static(range(MAX_BOXES)):
                if b < self.n_box[None]:
                    q = ti.abs(node - self.box_c[b]) - self.box_h[b]
                    if q.max() <= 1e-3 * dx:  # tolerance: faces on grid nodes count as inside
                        # inside the box: push out through the nearest face (the largest q), so
                        # the sides block (a 3-cell hurdle did not); ties go to the top/bottom.
                        # The top row and the one below it keep the top normal: a particle
                        # resting on the top reaches that row, and side normals there braked
                        # a block sliding on the 2-cell balancing stick (0.9 vs 3.8 mm travel)
                        ax = 1
                        if node[1] < self.box_c[b][1] + self.box_h[b][1] - 1.001 * dx:
                            if q[0] > q[1] and q[0] >= q[2]:
                                ax = 0
                            elif q[2] > q[1] and q[2] > q[0]:
                                ax = 2
                        nrm = ti.Vector.zero(float, 3)
                        for d in ti.static(range(3)):
                            if d == ax:
                                nrm[d] = 1.0 if node[d] >= self.box_c[b][d] else -1.0
                        v = _coulomb(v, nrm, mu)
            # domain walls: free slip, nothing leaves the box
            for d in ti.static(range(3)):
                idx_d = ti.Vector([i, j, k])[d]
                if idx_d < WALL_NODES and v[d] < 0:
                    v[d] = 0.0
                if idx_d >= dims[d] - WALL_NODES and v[d] > 0:
                    v[d] = 0.0
            out = v
        self.grid_v_out[s, I] = out

    @ti.func
    def g2p_particle(self, s, p):
        dims = self.dims[None]
        dt = self.dt[None]
        inv_dx = 1.0 / self.dx[None]
        base, fx = self._base(self.x[s, p])
        w = _weights(fx)
        new_v = ti.Vector.zero(float, 3)
        v_off = ti.Matrix.zero(float, 3, 3)  # sum_i w_i v_i offset_i^T
        for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
            weight, idx = _stencil_node(w, base, dims, i, j, k)
            wv = weight * self.grid_v_out[s, idx]
            new_v += wv
            v_off += wv.outer_product(ti.Vector([i, j, k], float))
        # APIC affine velocity: C = 4/dx^2 sum w v_i (x_i - x_p)^T (Hu et al. 2018 Eq. 17), with
        # x_i - x_p = (offset_i - fx) dx
        new_C = 4.0 * inv_dx * (v_off - new_v.outer_product(fx))
        if self.glued[p] != 0:
            new_v = ti.Vector.zero(float, 3)
            new_C = ti.Matrix.zero(float, 3, 3)
        self.v[s + 1, p] = new_v
        self.C[s + 1, p] = new_C
        self.x[s + 1, p] = self.x[s, p] + dt * new_v
        self.F[s + 1, p] = (ti.Matrix.identity(float, 3) + dt * new_C) @ self.F[s, p]

    @ti.kernel
    def substep(self, s: ti.i32, n: ti.i32, ncell: ti.i32):
        # particle slot s to s + 1 through grid slot s, in one launch: launching a kernel from
        # Python costs about 80 us, as much as running one of these loops on crawling's robot
        ti.loop_config(serialize=self.serial)
        for I in range(ncell):
            self.grid_v_in[s, I] = ti.Vector.zero(float, 3)
            self.grid_m[s, I] = 0.0
            self.grid_contact[s, I] = 0.0
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.stress_particle(s, p)
        # serial on the CPU, where the scatter's += are plain adds; float atomics compile to
        # compare-and-swap loops on x86, 6x slower here
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.p2g_particle(s, p)
        ti.loop_config(serialize=self.serial)
        for I in range(ncell):
            self.grid_node(s, I)
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.g2p_particle(s, p)

    @ti.kernel
    def grid_op(self, s: ti.i32, ncell: ti.i32):
        # the grid update alone, for its Taichi-generated adjoint ``grid_op.grad``
        ti.loop_config(serialize=self.serial)
        for I in range(ncell):
            self.grid_node(s, I)

    # ---------------------------------------------------------------- hand-written adjoints
    # Taichi's autodiff of ``stress`` and ``g2p`` cost 12x and 4.3x their forward loops here (the
    # 16 actuation gradients are float-atomic reductions over every particle, and the generated
    # gather adjoint keeps its intermediates on a stack); written out they cost 1.2x and 1.4x.
    # ``p2g``'s is written out too: it spares its reverse-mode compile, so only ``grid_op`` keeps
    # Taichi's autodiff. ``tests/sim/test_adjoints.py`` compares them with Taichi's. Like the
    # generated ones they accumulate into the input gradients.

    @ti.func
    def stress_particle_adjoint(self, s, p):
        inv_dx = 1.0 / self.dx[None]
        F = self.F[s, p]
        det = F.determinant()
        J = ti.max(det, 1e-6)
        I = ti.Matrix.identity(float, 3)
        g_aff = self.affine.grad[s, p]
        self.C.grad[s, p] = self.C.grad[s, p] + self.mass[p] * g_aff
        self.mass.grad[p] = self.mass.grad[p] + (g_aff * self.C[s, p]).sum()
        g = (-self.dt[None] * self.p_vol[None] * 4.0 * inv_dx * inv_dx) * g_aff  # d loss / d tau
        g_sym = g + g.transpose()
        a = 0.0
        for j in ti.static(range(MAX_GROUPS)):
            a += self.act_w[p][j] * self.act[j]
        d = self.fibre[p]
        Fd = F @ d
        self.mu.grad[p] = self.mu.grad[p] + (g * (F @ F.transpose() - I)).sum()
        self.lam.grad[p] = self.lam.grad[p] + g.trace() * ti.log(J)
        # d tau / d a = s (Fd)(Fd)^T; summed over the substeps, reduced over particles per frame
        self.act_dot[p] = self.act_dot[p] + self.strength[None] * Fd.dot(g @ Fd)
        # d/dF: mu (G + G^T) F, lambda tr(G) F^-T (d log J / dF), s a ((G + G^T) F d) d^T
        g_F = self.mu[p] * (g_sym @ F) + (self.strength[None] * a) * (g_sym @ Fd).outer_product(d)
        if det > 1e-6:
            g_F += (self.lam[p] * g.trace()) * F.inverse().transpose()
        self.F.grad[s, p] = self.F.grad[s, p] + g_F

    @ti.func
    def p2g_particle_adjoint(self, s, p):
        dims = self.dims[None]
        dx = self.dx[None]
        base, fx = self._base(self.x[s, p])
        w = _weights(fx)
        dw = _weight_grads(fx)
        m = self.mass[p]
        v = self.v[s, p]
        aff = self.affine[s, p]
        mv = m * v - dx * (aff @ fx)  # as in p2g
        g_mv = ti.Vector.zero(float, 3)  # sum_i w_i G_i, G_i = d loss / d grid_v_in_i
        g_m = 0.0
        g_mc = 0.0  # sum_i w_i d loss / d grid_contact_i
        touch = self._touch(self.x[s, p][1])
        g_fx = ti.Vector.zero(float, 3)
        g_off = ti.Matrix.zero(float, 3, 3)  # sum_i w_i G_i offset_i^T
        for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
            off = ti.Vector([i, j, k], float)
            weight, idx = _stencil_node(w, base, dims, i, j, k)
            g_node = self.grid_v_in.grad[s, idx]
            g_mass = self.grid_m.grad[s, idx]
            g_cont = self.grid_contact.grad[s, idx]
            # grid_v_in_i += w_i (m v + A dpos_i), grid_m_i += w_i m, grid_contact_i += w_i m touch
            g_mv += weight * g_node
            g_off += weight * g_node.outer_product(off)
            g_m += weight * g_mass
            g_mc += weight * g_cont
            grad_w = _stencil_weight_grad(w, dw, i, j, k)
            g_fx += (g_node.dot(mv + dx * (aff @ off)) + (g_mass + g_cont * touch) * m) * grad_w  # through the weight
        g_aff = dx * (g_off - g_mv.outer_product(fx))  # sum_i w_i G_i dpos_i^T
        self.v.grad[s, p] += m * g_mv
        self.affine.grad[s, p] += g_aff
        self.mass.grad[p] += g_mv.dot(v) + g_m + touch * g_mc
        # through dpos_i = (offset_i - fx) dx: sum_i -dx w_i A^T G_i = -dx A^T g_mv
        g_fx -= dx * (aff.transpose() @ g_mv)
        self.x.grad[s, p] += g_fx / dx
        # through the touch ramp: d touch / d y = -1 / (half a spacing) on the ramp
        if touch > 0.0 and touch < 1.0:
            self.x.grad[s, p][1] -= m * g_mc / self.half_spacing[None]

    @ti.func
    def g2p_particle_adjoint(self, s, p):
        dims = self.dims[None]
        dt = self.dt[None]
        inv_dx = 1.0 / self.dx[None]
        base, fx = self._base(self.x[s, p])
        w = _weights(fx)
        dw = _weight_grads(fx)
        g_x1 = self.x.grad[s + 1, p]
        g_F1 = self.F.grad[s + 1, p]
        # x' = x + dt v', F' = (I + dt C') F; C[s + 1] is C' (zero for glued particles)
        self.x.grad[s, p] += g_x1
        self.F.grad[s, p] += (ti.Matrix.identity(float, 3) + dt * self.C[s + 1, p]).transpose() @ g_F1
        if self.glued[p] == 0:
            g_v = self.v.grad[s + 1, p] + dt * g_x1
            g_C = self.C.grad[s + 1, p] + dt * (g_F1 @ self.F[s, p].transpose())
            g_fx = ti.Vector.zero(float, 3)
            # v' = sum w v_i, C' = 4/dx sum w v_i dpos_i^T: d/dv_i = w (g_v + 4/dx G_C dpos_i),
            # dpos_i = offset_i - fx
            g_v0 = g_v - 4.0 * inv_dx * (g_C @ fx)
            for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
                weight, idx = _stencil_node(w, base, dims, i, j, k)
                g_node = g_v0 + 4.0 * inv_dx * (g_C @ ti.Vector([i, j, k], float))
                self.grid_v_out.grad[s, idx] += weight * g_node
                grad_w = _stencil_weight_grad(w, dw, i, j, k)
                g_fx += self.grid_v_out[s, idx].dot(g_node) * grad_w  # through the weight
            # through dpos_i: sum_i -4/dx w_i G_C^T v_i = -4/dx G_C^T v'
            g_fx -= 4.0 * inv_dx * (g_C.transpose() @ self.v[s + 1, p])
            self.x.grad[s, p] += inv_dx * g_fx

    @ti.kernel
    def reduce_act_grad(self, n: ti.i32):
        # a_p = sum_j w_pj a_j: d/da_j = sum_p w_pj act_dot_p, d/dw_pj = act_dot_p a_j
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            for j in ti.static(range(MAX_GROUPS)):
                self.act.grad[j] += self.act_w[p][j] * self.act_dot[p]
                self.act_w.grad[p][j] += self.act_dot[p] * self.act[j]

    @ti.kernel
    def g2p_adjoint(self, s: ti.i32, n: ti.i32):
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.g2p_particle_adjoint(s, p)

    @ti.kernel
    def particle_adjoint(self, s: ti.i32, n: ti.i32):
        """Substep s's scatter and stress adjoints, then (s > 0) substep s - 1's gather adjoint,
        which needs only this particle's gradients at slot s: one pass over the particles, and
        one launch, between two ``grid_op.grad``. The gather adjoint scatters into the grid
        gradients: plain adds where the loop is serial (the CPU), atomic ones on a GPU."""
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.p2g_particle_adjoint(s, p)
            self.stress_particle_adjoint(s, p)
            if s > 0:
                self.g2p_particle_adjoint(s - 1, p)
