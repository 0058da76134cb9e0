"""Taichi fields and kernels of the MLS-MPM solver (imported only after ``ti.init``).

The layout follows the paper's simulator (SoftZoo / DiffTaichi style MLS-MPM) with two choices made
for compile time and memory on a laptop CPU:

* every per-substep quantity lives in a slot ``s`` of a buffer holding one frame
  (``substeps + 1`` particle slots, ``substeps`` grid slots), so the reverse pass of a frame needs
  no recomputation of the grid and memory does not grow with the horizon;
* the grid is a flat array addressed with runtime dimensions, so one compiled kernel set serves
  every task's box-shaped grid (and the offline cache is hit across tasks).

Kernels are kept small (stress, scatter, grid update, gather) because Taichi's reverse-mode compile
time grows super-linearly with kernel size.
"""


import taichi as ti

N_BOX = 2  # static colliders per scene (balancing stick / landing target / hurdle need one)
N_ACT = 16  # actuator groups


@ti.func
def _weights(fx):
    # quadratic B-spline weights (MLS-MPM, Hu et al. 2018 Eq. 4 with the quadratic kernel)
    return [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]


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

    def __init__(self, n_cap: int, g_cap: int, substeps: int):
        self.n_cap, self.g_cap, self.substeps = n_cap, g_cap, substeps
        S = substeps
        vec = lambda shape: ti.Vector.field(3, float, shape=shape, needs_grad=True)  # noqa: E731
        mat = lambda shape: ti.Matrix.field(3, 3, float, shape=shape, needs_grad=True)  # noqa: E731
        self.x, self.v = vec((S + 1, n_cap)), vec((S + 1, n_cap))
        self.C, self.F = mat((S + 1, n_cap)), mat((S + 1, n_cap))
        self.affine = mat((S, n_cap))
        self.grid_v_in = vec((S, g_cap))
        self.grid_m = ti.field(float, shape=(S, g_cap), needs_grad=True)
        self.grid_v_out = vec((S, g_cap))
        self.act = ti.field(float, shape=N_ACT, needs_grad=True)
        # per-particle material, differentiable for design optimisation (baseline representations)
        self.mass = ti.field(float, shape=n_cap, needs_grad=True)
        self.mu = ti.field(float, shape=n_cap, needs_grad=True)
        self.lam = ti.field(float, shape=n_cap, needs_grad=True)
        # weight of each actuator group in a particle's muscle (one-hot for a robotized robot)
        self.act_w = ti.Vector.field(N_ACT, float, shape=n_cap, needs_grad=True)
        self.glued = ti.field(ti.i32, shape=n_cap)
        self.fibre = ti.Vector.field(3, float, shape=n_cap)
        # scene constants
        self.origin = ti.Vector.field(3, float, shape=())
        self.dims = ti.Vector.field(3, ti.i32, shape=())
        self.gravity = ti.Vector.field(3, float, shape=())
        self.box_c = ti.Vector.field(3, float, shape=N_BOX)
        self.box_h = ti.Vector.field(3, float, shape=N_BOX)
        self.n_box = ti.field(ti.i32, shape=())
        # scalars: dx, inv_dx, dt, p_vol, friction, strength, ground node index (as float), ground on
        self.dx = ti.field(float, shape=())
        self.dt = ti.field(float, shape=())
        self.p_vol = ti.field(float, shape=())
        self.friction = ti.field(float, shape=())
        self.strength = ti.field(float, shape=())
        self.ground_j = ti.field(ti.i32, shape=())
        self.m_eps = ti.field(float, shape=())

    # ---------------------------------------------------------------- host <-> fields
    @ti.kernel
    def load_state(self, s: ti.i32, n: ti.i32, st: ti.types.ndarray()):
        for p in range(n):
            for d in ti.static(range(3)):
                self.x[s, p][d] = st[p, d]
                self.v[s, p][d] = st[p, 3 + d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                self.C[s, p][a, b] = st[p, 6 + 3 * a + b]
                self.F[s, p][a, b] = st[p, 15 + 3 * a + b]

    @ti.kernel
    def store_state(self, s: ti.i32, n: ti.i32, st: ti.types.ndarray()):
        for p in range(n):
            for d in ti.static(range(3)):
                st[p, d] = self.x[s, p][d]
                st[p, 3 + d] = self.v[s, p][d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                st[p, 6 + 3 * a + b] = self.C[s, p][a, b]
                st[p, 15 + 3 * a + b] = self.F[s, p][a, b]

    @ti.kernel
    def load_state_grad(self, s: ti.i32, n: ti.i32, st: ti.types.ndarray()):
        for p in range(n):
            for d in ti.static(range(3)):
                self.x.grad[s, p][d] = st[p, d]
                self.v.grad[s, p][d] = st[p, 3 + d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                self.C.grad[s, p][a, b] = st[p, 6 + 3 * a + b]
                self.F.grad[s, p][a, b] = st[p, 15 + 3 * a + b]

    @ti.kernel
    def store_state_grad(self, s: ti.i32, n: ti.i32, st: ti.types.ndarray()):
        for p in range(n):
            for d in ti.static(range(3)):
                st[p, d] = self.x.grad[s, p][d]
                st[p, 3 + d] = self.v.grad[s, p][d]
            for a, b in ti.static(ti.ndrange(3, 3)):
                st[p, 6 + 3 * a + b] = self.C.grad[s, p][a, b]
                st[p, 15 + 3 * a + b] = self.F.grad[s, p][a, b]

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
        for p in range(n):
            self.mass[p] = mass[p]
            self.mu[p] = mu[p]
            self.lam[p] = lam[p]
            for j in ti.static(range(N_ACT)):
                self.act_w[p][j] = act_w[p, j]
            self.glued[p] = glued[p]
            for d in ti.static(range(3)):
                self.fibre[p][d] = fibre[p, d]

    @ti.kernel
    def store_material_grad(self, n: ti.i32, out: ti.types.ndarray()):
        # columns: mass, mu, lambda, then the weight of each actuator group
        for p in range(n):
            out[p, 0] = self.mass.grad[p]
            out[p, 1] = self.mu.grad[p]
            out[p, 2] = self.lam.grad[p]
            for j in ti.static(range(N_ACT)):
                out[p, 3 + j] = self.act_w.grad[p][j]

    @ti.kernel
    def clear_grads(self, n: ti.i32, ncell: ti.i32):
        for s, p in ti.ndrange(self.substeps + 1, n):
            self.x.grad[s, p] = ti.Vector.zero(float, 3)
            self.v.grad[s, p] = ti.Vector.zero(float, 3)
            self.C.grad[s, p] = ti.Matrix.zero(float, 3, 3)
            self.F.grad[s, p] = ti.Matrix.zero(float, 3, 3)
        for s, p in ti.ndrange(self.substeps, n):
            self.affine.grad[s, p] = ti.Matrix.zero(float, 3, 3)
        for s, i in ti.ndrange(self.substeps, ncell):
            self.grid_v_in.grad[s, i] = ti.Vector.zero(float, 3)
            self.grid_m.grad[s, i] = 0.0
            self.grid_v_out.grad[s, i] = ti.Vector.zero(float, 3)
        for a in range(N_ACT):
            self.act.grad[a] = 0.0
        for p in range(n):
            self.mass.grad[p] = 0.0
            self.mu.grad[p] = 0.0
            self.lam.grad[p] = 0.0
            self.act_w.grad[p] = ti.Vector.zero(float, N_ACT)

    # ---------------------------------------------------------------- one substep
    @ti.kernel
    def clear_grid(self, ncell: ti.i32):
        for s, i in ti.ndrange(self.substeps, ncell):
            self.grid_v_in[s, i] = ti.Vector.zero(float, 3)
            self.grid_m[s, i] = 0.0

    @ti.kernel
    def stress(self, s: ti.i32, n: ti.i32):
        for p in range(n):
            inv_dx = 1.0 / self.dx[None]
            F = self.F[s, p]
            J = ti.max(F.determinant(), 1e-6)
            I = ti.Matrix.identity(float, 3)
            # neo-Hookean Kirchhoff stress tau = mu (F F^T - I) + lambda log(J) I
            tau = self.mu[p] * (F @ F.transpose() - I) + self.lam[p] * ti.log(J) * I
            # SoftZoo muscle: tau += s a(t) (F d)(F d)^T along the fibre d, with a particle's
            # actuation a(t) = sum_j w_pj a_j(t) over the groups (w one-hot unless designed)
            a = 0.0
            for j in ti.static(range(N_ACT)):
                a += self.act_w[p][j] * self.act[j]
            Fd = F @ self.fibre[p]
            tau += self.strength[None] * a * Fd.outer_product(Fd)
            # MLS-MPM fused force + APIC term (Hu et al. 2018 Eq. 29): -dt V_p 4/dx^2 tau + m_p C_p
            self.affine[s, p] = (-self.dt[None] * self.p_vol[None] * 4.0 * inv_dx * inv_dx) * tau + self.mass[
                p
            ] * self.C[s, p]

    @ti.func
    def _base(self, xp):
        X = (xp - self.origin[None]) / self.dx[None]
        base = ti.cast(X - 0.5, ti.i32)
        # particles that left the grid are reported by the host; clamping keeps memory access valid
        base = ti.max(ti.min(base, self.dims[None] - 3), 0)
        return base, X - ti.cast(base, float)

    @ti.kernel
    def p2g(self, s: ti.i32, n: ti.i32):
        # serial scatter: plain adds beat the CAS loops float atomics compile to on x86 (6x here)
        ti.loop_config(serialize=True)
        for p in range(n):
            dims = self.dims[None]
            dx = self.dx[None]
            base, fx = self._base(self.x[s, p])
            w = _weights(fx)
            mv = self.mass[p] * self.v[s, p]
            aff = self.affine[s, p]
            for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([i, j, k])
                dpos = (ti.cast(off, float) - fx) * dx
                weight = w[i][0] * w[j][1] * w[k][2]
                idx = ((base[0] + i) * dims[1] + base[1] + j) * dims[2] + base[2] + k
                self.grid_v_in[s, idx] += weight * (mv + aff @ dpos)
                self.grid_m[s, idx] += weight * self.mass[p]

    @ti.kernel
    def grid_op(self, s: ti.i32, ncell: ti.i32):
        for I in range(ncell):
            dims = self.dims[None]
            dt = self.dt[None]
            dx = self.dx[None]
            mu = self.friction[None]
            gj = self.ground_j[None]
            m = self.grid_m[s, I]
            out = ti.Vector.zero(float, 3)
            # nodes at the far edge of a stencil get masses near float underflow: their velocity is
            # meaningless and d(v/m)/dm = -v/m^2 overflows to inf (NaN gradients in float32)
            if m > self.m_eps[None]:
                i = I // (dims[1] * dims[2])
                j = (I // dims[2]) % dims[1]
                k = I % dims[2]
                v = self.grid_v_in[s, I] / m + dt * self.gravity[None]
                if j <= gj:
                    v = _coulomb(v, ti.Vector([0.0, 1.0, 0.0]), mu)
                node = self.origin[None] + ti.Vector([i, j, k]) * dx
                for b in ti.static(range(N_BOX)):
                    if b < self.n_box[None]:
                        q = ti.abs(node - self.box_c[b]) - self.box_h[b]
                        if q.max() <= 1e-3 * dx:  # tolerance: faces on grid nodes count as inside
                            # inside the box: push out through the nearest face, except that nodes
                            # within 1.5 cells of the top/bottom face use it: a stick only 2 cells
                            # wide would otherwise brake a robot resting on it with side normals
                            ax = 1
                            if q[1] < -1.5 * dx:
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
                    if idx_d < 3 and v[d] < 0:
                        v[d] = 0.0
                    if idx_d >= dims[d] - 3 and v[d] > 0:
                        v[d] = 0.0
                out = v
            self.grid_v_out[s, I] = out

    @ti.kernel
    def g2p(self, s: ti.i32, n: ti.i32):
        # serial: the gather's adjoint is a scatter into the grid gradients, where float CAS loops
        # cost more than the lost parallelism (g2p.grad 43 -> ms per frame here)
        ti.loop_config(serialize=True)
        for p in range(n):
            dims = self.dims[None]
            dt = self.dt[None]
            inv_dx = 1.0 / self.dx[None]
            base, fx = self._base(self.x[s, p])
            w = _weights(fx)
            new_v = ti.Vector.zero(float, 3)
            new_C = ti.Matrix.zero(float, 3, 3)
            for i, j, k in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([i, j, k])
                dpos = ti.cast(off, float) - fx
                weight = w[i][0] * w[j][1] * w[k][2]
                idx = ((base[0] + i) * dims[1] + base[1] + j) * dims[2] + base[2] + k
                gv = self.grid_v_out[s, idx]
                new_v += weight * gv
                # APIC affine velocity: C = 4/dx^2 sum w v (x_i - x_p)^T (Hu et al. 2018 Eq. 17)
                new_C += 4.0 * inv_dx * weight * gv.outer_product(dpos)
            if self.glued[p] != 0:
                new_v = ti.Vector.zero(float, 3)
                new_C = ti.Matrix.zero(float, 3, 3)
            self.v[s + 1, p] = new_v
            self.C[s + 1, p] = new_C
            self.x[s + 1, p] = self.x[s, p] + dt * new_v
            self.F[s + 1, p] = (ti.Matrix.identity(float, 3) + dt * new_C) @ self.F[s, p]
