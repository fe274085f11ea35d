"""The multibody stage: MultiBody parts of a FlatModel -> equations of motion.

Runs right after elaborate (FlatModel -> FlatModel). Mechanical frames are no
energy domain of the linear-graph method: the stdlib's MultiBody classes are
marker classes (`annotation(__mdlc_multibody = "Body")`) whose parameters and
frame connections elaborate records (FlatModel.multibody_parts,
FlatModel.frame_connections). This stage, following the paper's mechanical
layer:

1. merges connected frames, then lumps everything joined rigidly (fixed
   translations and rotations, box bodies, Fixed, the World) by a depth-first
   search into rigid groups; the bodies of a group form one composite body
   (mass, centre of mass, inertia about it: parallel-axis theorem in rotated
   frames);
2. builds the tree of composite bodies over the joints (Revolute, Prismatic)
   from the world's group. A joint closing a loop is redundant when it joins
   the same two groups as one tree joint, along the same line (revolute) or
   direction (prismatic): it is removed and its variables follow the kept
   joint's (phi_r = s*phi_k + c); any other loop is reported as a closed or
   over-constrained kinematic loop with its bodies and joints;
3. derives M(q), the velocity terms and G(q) of the joint tree with sympy
   (Lagrange: T = 1/2 q'^T M q', h_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i)
   q'_j q'_k + dV/dq_i) and appends, per kept joint i,
       sum_j M_ij*a_j + h_i = tau_i (+ s*tau_r of the joints removed onto it)
   where a, tau are the joint's variables; tau is the through variable of the
   joint's 1D `axis -> support` edge, so Rotational/Translational components
   (motors, gears, springs, dampers) act on the joint. It also defines
   world.kineticEnergy and world.potentialEnergy.

Parameters of MultiBody parts enter the equations as numbers: they are marked
structural (changing one needs a recompile; `--param` refuses it).
"""
from __future__ import annotations

import math
from dataclasses import replace

import sympy as sp

from .ir import expr as fx
from .ir.flat import REFERENCE, ElementKind, FlatEquation, FlatModel
from .ir.multibody import MultiBodyInfo
from .ir.source import MdlcError, Span

_BODIES = ("Body", "BodyBox")
_JOINTS = ("Revolute", "Prismatic")
_RIGID = ("FixedTranslation", "FixedRotation", "BodyBox", "Fixed")
_FRAMES = {"World": ("frame_b",), "Fixed": ("frame_b",), "Body": ("frame_a",),
           "BodyBox": ("frame_a", "frame_b"), "FixedTranslation": ("frame_a", "frame_b"),
           "FixedRotation": ("frame_a", "frame_b"), "Revolute": ("frame_a", "frame_b"),
           "Prismatic": ("frame_a", "frame_b")}
_TOL = 1e-9


def run(flat: FlatModel) -> FlatModel:
    """The stage proper (mdlc.multibody calls it for models with MultiBody parts)."""
    return _Stage(flat).run()


# ------------------------------------------------------------ small 3D helpers (numbers)

def _rot(n, angle):
    """Rotation matrix (sympy) about unit axis n by angle: resolves frame_b vectors in frame_a."""
    c, s = sp.cos(angle), sp.sin(angle)
    nx, ny, nz = n
    K = sp.Matrix([[0, -nz, ny], [nz, 0, -nx], [-ny, nx, 0]])
    nn = sp.Matrix([[nx], [ny], [nz]])
    return sp.eye(3) * c + K * s + (1 - c) * (nn * nn.T)


def _num(x: float):
    if float(x).is_integer():
        return sp.Integer(int(x))
    return sp.Float(x)


def _compose(a, b):
    return (a[0] * b[0], a[1] + a[0] * b[1])


def _inverse(a):
    rt = a[0].T
    return (rt, -rt * a[1])


_IDENT = (sp.eye(3), sp.zeros(3, 1))


class _Stage:
    def __init__(self, flat: FlatModel) -> None:
        self.flat = flat
        self.parts = dict(flat.multibody_parts)
        self.kinds: dict[str, str] = dict(flat.multibody_parts)
        self.grounded: list[str] = []

    # ------------------------------------------------------------ parameters
    def span(self, path: str) -> Span | None:
        """Where the user placed the part: its first frame connection, else a declaration."""
        for cn in self.flat.frame_connections:
            if cn.a.startswith(path + ".") or cn.b.startswith(path + "."):
                return cn.span
        for name, v in self.flat.variables.items():
            if name.startswith(path + "."):
                return v.span
        return self.flat.span

    def par(self, path: str, name: str) -> float:
        var = self.flat.variables.get(f"{path}.{name}")
        if var is None or var.value is None:
            raise MdlcError(f"MultiBody part '{path}' has no parameter value '{name}'",
                            self.span(path))
        var.structural = True
        return float(var.value)

    def vec(self, path: str, name: str) -> list[float]:
        return [self.par(path, f"{name}[{k}]") for k in (1, 2, 3)]

    def unit(self, path: str, name: str) -> list[float]:
        v = self.vec(path, name)
        norm = math.sqrt(sum(x * x for x in v))
        if norm < 1e-12:
            raise MdlcError(f"'{path}.{name}' must not be the zero vector", self.span(path))
        return [x / norm for x in v]

    def exact_unit(self, path: str, name: str):
        v = self.unit(path, name)
        return [_num(x) for x in v]

    # ------------------------------------------------------------ the stage
    def run(self) -> FlatModel:
        flat = self.flat
        worlds = [p for p, k in self.kinds.items() if k == "World"]
        if len(worlds) != 1:
            raise MdlcError(f"a model with MultiBody parts needs exactly one MultiBody.World "
                            f"(found {len(worlds)}{': ' + ', '.join(worlds) if worlds else ''})",
                            flat.span)
        self.world = worlds[0]
        self._frames()
        self._rigid_groups()
        self._bodies()
        self._joint_tree()
        info = MultiBodyInfo(
            bodies=[p for p, k in flat.multibody_parts if k in _BODIES],
            composite_bodies=[list(self.members[g]) for g in self._tree_order() if self.members[g]],
            removed_joints=[r for r, _ in self.removed],
            tree_joints=[j for j, *_ in self.tree])
        equations = self._equations()
        flat.equations = [e for e in flat.equations if not self._dropped(e)] + equations
        flat.edges = [self._edge(e) for e in flat.edges]
        for t in self.grounded:  # an unconnected support: as if disabled (the fixed housing)
            del flat.terminals[t]
            for name in [v for v in flat.variables if v.startswith(t + ".")]:
                del flat.variables[name]
        flat.multibody = info
        flat.components = list(flat.components)
        return flat

    def _frames(self) -> None:
        parent: dict[str, str] = {}

        def find(x: str) -> str:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x
        for path, kind in self.kinds.items():
            if kind not in _FRAMES:
                raise MdlcError(f"unknown MultiBody part kind '{kind}' of '{path}'",
                                self.span(path))
            for f in _FRAMES[kind]:
                parent[f"{path}.{f}"] = f"{path}.{f}"
        for cn in self.flat.frame_connections:
            for t in (cn.a, cn.b):
                if t not in parent:
                    raise MdlcError(f"'{t}' is not a frame of a MultiBody part", cn.span)
            parent[find(cn.a)] = find(cn.b)
        self.frame_node = {f: find(f) for f in parent}

    def _rigid_groups(self) -> None:
        """DFS over rigid links: group of each frame node, and the node's pose in the
        group's root (the world frame for the world's group)."""
        links: dict[str, list[tuple[str, tuple, str]]] = {n: [] for n in self.frame_node.values()}
        node = self.frame_node
        for path, kind in self.kinds.items():
            if kind not in _RIGID:
                continue
            if kind == "Fixed":
                a, b = node[f"{self.world}.frame_b"], node[f"{path}.frame_b"]
                t = (sp.eye(3), sp.Matrix([_num(x) for x in self.vec(path, "r")]))
            else:
                a, b = node[f"{path}.frame_a"], node[f"{path}.frame_b"]
                r = sp.Matrix([_num(x) for x in self.vec(path, "r")])
                if kind == "FixedRotation":
                    t = (_rot(self.exact_unit(path, "n"), _num(self.par(path, "angle"))), r)
                else:
                    t = (sp.eye(3), r)
            links[a].append((b, t, path))
            links[b].append((a, _inverse(t), path))
        self.group: dict[str, int] = {}
        self.pose: dict[str, tuple] = {}  # frame node -> pose in its group's root
        self.group_order: list[int] = []
        self.group_parts: dict[int, list[str]] = {}
        roots = [node[f"{self.world}.frame_b"]] + sorted(set(node.values()))
        for root in roots:
            if root in self.group:
                continue
            g = len(self.group_order)
            self.group_order.append(g)
            self.group_parts[g] = []
            self.group[root], self.pose[root] = g, _IDENT
            stack = [root]
            while stack:
                n = stack.pop()
                for m, t, part in links[n]:
                    pose = _compose(self.pose[n], t)
                    if part not in self.group_parts[g]:
                        self.group_parts[g].append(part)
                    if m in self.group:
                        if not _close(self.pose[m], pose):
                            raise MdlcError(f"the fixed connections around '{part}' close a "
                                            f"rigid loop that does not fit together", self.span(part))
                        continue
                    self.group[m], self.pose[m] = g, pose
                    stack.append(m)
        self.ground = 0

    def _bodies(self) -> None:
        """Composite body of each group: mass, centre of mass and inertia about it,
        resolved in the group's root frame."""
        self.members: dict[int, list[str]] = {g: [] for g in self.group_order}
        acc: dict[int, list] = {g: [] for g in self.group_order}
        for path, kind in self.flat.multibody_parts:
            if kind not in _BODIES:
                continue
            if kind == "Body":
                m = self.par(path, "m")
                c = self.vec(path, "r_CM")
                I = [[self.par(path, "I_11"), self.par(path, "I_21"), self.par(path, "I_31")],
                     [self.par(path, "I_21"), self.par(path, "I_22"), self.par(path, "I_32")],
                     [self.par(path, "I_31"), self.par(path, "I_32"), self.par(path, "I_33")]]
            else:
                m, c, I = self._box(path)
            fa = self.frame_node[f"{path}.frame_a"]
            g = self.group[fa]
            R, p = self.pose[fa]
            cg = p + R * sp.Matrix([_num(x) for x in c])
            Ig = R * sp.Matrix([[_num(x) for x in row] for row in I]) * R.T
            self.members[g].append(path)
            acc[g].append((_num(m), cg, Ig))
        self.mass: dict[int, tuple] = {}
        for g, items in acc.items():
            mt = sum((m for m, _, _ in items), sp.Integer(0))
            if not items or mt == 0:
                self.mass[g] = (sp.Integer(0), sp.zeros(3, 1), sp.zeros(3, 3))
                continue
            C = sum((m * c for m, c, _ in items), sp.zeros(3, 1)) / mt
            I = sp.zeros(3, 3)
            for m, c, Ib in items:
                d = c - C
                I += Ib + m * ((d.T * d)[0] * sp.eye(3) - d * d.T)
            self.mass[g] = (mt, C, I)

    def _box(self, path: str):
        r = self.vec(path, "r")
        r_shape = self.vec(path, "r_shape")
        ld = [a - b for a, b in zip(r, r_shape)]
        norm = math.sqrt(sum(x * x for x in ld))
        if norm < 1e-12:
            raise MdlcError(f"BodyBox '{path}': r - r_shape must not be zero", self.span(path))
        e1 = [x / norm for x in ld]  # the length direction; the length is a parameter (MSL)
        length = self.par(path, "length")
        wd = self.vec(path, "widthDirection")
        dot = sum(a * b for a, b in zip(wd, e1))
        e2 = [a - dot * b for a, b in zip(wd, e1)]
        n2 = math.sqrt(sum(x * x for x in e2))
        if n2 < 1e-12:
            raise MdlcError(f"BodyBox '{path}': widthDirection is parallel to the length "
                            f"direction", self.span(path))
        e2 = [x / n2 for x in e2]
        e3 = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
              e1[0] * e2[1] - e1[1] * e2[0]]
        w, h = self.par(path, "width"), self.par(path, "height")
        wi, hi = self.par(path, "innerWidth"), self.par(path, "innerHeight")
        rho = self.par(path, "density")
        mo, mi = rho * length * w * h, rho * length * wi * hi
        m = mo - mi
        diag = [mo * (w * w + h * h) / 12 - mi * (wi * wi + hi * hi) / 12,
                mo * (length ** 2 + h * h) / 12 - mi * (length ** 2 + hi * hi) / 12,
                mo * (length ** 2 + w * w) / 12 - mi * (length ** 2 + wi * wi) / 12]
        E = [e1, e2, e3]  # rows: box axes resolved in frame_a
        I = [[sum(E[k][i] * diag[k] * E[k][j] for k in range(3)) for j in range(3)]
             for i in range(3)]
        c = [r_shape[i] + e1[i] * length / 2 for i in range(3)]
        return m, c, I

    # ------------------------------------------------------------ joint tree
    def _joint_tree(self) -> None:
        node = self.frame_node
        joints = [(p, k) for p, k in self.flat.multibody_parts if k in _JOINTS]
        self.jinfo: dict[str, dict] = {}
        for path, kind in joints:
            fa, fb = node[f"{path}.frame_a"], node[f"{path}.frame_b"]
            ga, gb = self.group[fa], self.group[fb]
            names = ("phi", "w", "a", "tau") if kind == "Revolute" else ("s", "v", "a", "f")
            self.jinfo[path] = dict(kind=kind, fa=fa, fb=fb, ga=ga, gb=gb,
                                    n=self.exact_unit(path, "n"),
                                    q=f"{path}.{names[0]}", qd=f"{path}.{names[1]}",
                                    qdd=f"{path}.{names[2]}", tau=f"{path}.{names[3]}")
            if ga == gb:
                raise MdlcError(
                    f"joint '{path}' connects two frames of one rigid group (bodies: "
                    f"{self._describe(ga)}): the group is over-constrained", self.span(path))
        # breadth-first from the world's group, in declaration order
        self.tree: list[tuple[str, int, int]] = []  # (joint, parent group, child group)
        self.parent_joint: dict[int, str] = {}
        reached = {self.ground}
        pending = list(joints)
        closing: list[str] = []
        frontier = [self.ground]
        while frontier:
            nxt = []
            for g in frontier:
                for path, _ in list(pending):
                    j = self.jinfo[path]
                    if g not in (j["ga"], j["gb"]):
                        continue
                    other = j["gb"] if j["ga"] == g else j["ga"]
                    pending.remove((path, _))
                    if other in reached:
                        closing.append(path)
                        continue
                    reached.add(other)
                    self.tree.append((path, g, other))
                    self.parent_joint[other] = path
                    nxt.append(other)
            frontier = nxt
        unreached = [g for g in self.group_order if g not in reached and self.members[g]]
        if unreached:
            raise MdlcError(f"bodies {self._describe(unreached[0])} are not connected to the "
                            f"world by joints (free-flying bodies are not supported)",
                            self.span(self.members[unreached[0]][0]))
        self.index = {j: k for k, (j, _, _) in enumerate(self.tree)}
        self.q = [sp.Symbol(f"q{k}") for k in range(len(self.tree))]
        self.qd = [sp.Symbol(f"qd{k}") for k in range(len(self.tree))]
        self._kinematics()
        self.removed: list[tuple[str, tuple]] = []
        for path in closing:
            self.removed.append((path, self._redundant(path)))

    def _tree_order(self) -> list[int]:
        order = [self.ground] + [gc for _, _, gc in self.tree]
        return order + [g for g in self.group_order if g not in order]

    def _describe(self, g: int) -> str:
        if g == self.ground:
            return "{" + ", ".join(["world"] + self.members[g]) + "}"
        return "{" + ", ".join(self.members[g] or self.group_parts[g]) + "}"

    def _kinematics(self) -> None:
        """World pose of every group's root, and the angular-velocity Jacobian."""
        n = len(self.tree)
        self.gpose: dict[int, tuple] = {self.ground: _IDENT}
        self.jw: dict[int, sp.Matrix] = {self.ground: sp.zeros(3, n)}
        self.sign: dict[str, int] = {}
        for path, gp, gc in self.tree:
            j = self.jinfo[path]
            k = self.index[path]
            q = self.q[k]
            forward = j["ga"] == gp
            pf, cf = (j["fa"], j["fb"]) if forward else (j["fb"], j["fa"])
            self.sign[path] = 1 if forward else -1
            nvec = sp.Matrix(j["n"])
            T = (_rot(j["n"], q), sp.zeros(3, 1)) if j["kind"] == "Revolute" else \
                (sp.eye(3), nvec * q)
            parent_frame = _compose(self.gpose[gp], self.pose[pf])
            child_frame = _compose(parent_frame, T if forward else _inverse(T))
            self.gpose[gc] = _compose(child_frame, _inverse(self.pose[cf]))
            J = self.jw[gp].copy()
            if j["kind"] == "Revolute":
                axis = parent_frame[0] * nvec * self.sign[path]
                for i in range(3):
                    J[i, k] += axis[i]
            self.jw[gc] = J

    def _frame_world(self, frame: str, subs: dict) -> tuple:
        g = self.group[frame]
        R, p = _compose(self.gpose[g], self.pose[frame])
        return (sp.Matrix(R).subs(subs).evalf(), sp.Matrix(p).subs(subs).evalf())

    def _redundant(self, path: str) -> tuple:
        """(kept joint, s, c): joint `path` moves as q_path = s*q_kept + c, else an error."""
        j = self.jinfo[path]
        a, b = j["ga"], j["gb"]
        tree_between = [t for t, gp, gc in self.tree if {gp, gc} == {a, b}]
        if not tree_between:
            loop = self._loop(a, b) + [path]
            groups = sorted({g for t in loop for g in (self.jinfo[t]["ga"], self.jinfo[t]["gb"])})
            raise MdlcError(
                f"closed kinematic loop through joints {', '.join(loop)} and bodies "
                f"{', '.join(self._describe(g) for g in groups)}: closed loops are not "
                f"supported (only redundant joints that duplicate another joint between the "
                f"same two bodies are removed)", self.span(path))
        kept = tree_between[0]
        k = self.jinfo[kept]
        zero = {q: 0 for q in self.q}
        Ra, pa = self._frame_world(j["fa"], zero)
        Rb, pb = self._frame_world(j["fb"], zero)
        Rka, pka = self._frame_world(k["fa"], zero)
        d = Ra * sp.Matrix(j["n"])
        dk = Rka * sp.Matrix(k["n"])
        cross = d.cross(dk)
        why = ""
        if j["kind"] != k["kind"]:
            why = f"it is a {j['kind'].lower()} joint and '{kept}' a {k['kind'].lower()} joint"
        elif cross.norm() > 1e-9:
            why = f"its axis is not parallel to the axis of '{kept}'"
        elif j["kind"] == "Revolute" and (pa - pka).cross(dk).norm() > 1e-9:
            why = f"its axis is parallel to, but not on the axis of '{kept}'"
        if why:
            raise MdlcError(
                f"joint '{path}' over-constrains bodies {self._describe(a)} and "
                f"{self._describe(b)}, already joined by '{kept}': {why} (a kinematic loop "
                f"that locks the motion is not supported)", self.span(path))
        # theta, the motion of group b relative to group a: sk*q_kept about dk, and
        # q_path - c0 about d (a is this joint's frame_a group); d = s*dk
        sk = 1 if k["ga"] == a else -1
        s = 1 if (d.T * dk)[0] > 0 else -1
        factor = sk * s
        Rrel = Ra.T * Rb
        if j["kind"] == "Revolute":
            if (pb - pa).norm() > 1e-9:
                raise MdlcError(f"redundant joint '{path}' does not fit: its frames are "
                                f"{float((pb - pa).norm()):g} m apart", self.span(path))
            nr = sp.Matrix(j["n"])
            vee = sp.Matrix([Rrel[2, 1] - Rrel[1, 2], Rrel[0, 2] - Rrel[2, 0],
                             Rrel[1, 0] - Rrel[0, 1]])
            c0 = math.atan2(float((nr.T * vee)[0]) / 2, (float(Rrel.trace()) - 1) / 2)
            check = _rot(j["n"], c0).evalf()
        else:
            c0 = float((Ra.T * (pb - pa)).dot(sp.Matrix(j["n"])))
            check = sp.eye(3)
            lateral = Ra.T * (pb - pa) - sp.Matrix(j["n"]) * c0
            if lateral.norm() > 1e-9:
                raise MdlcError(f"redundant joint '{path}' does not fit: its frames are offset "
                                f"across its axis", self.span(path))
        if (Rrel - check).norm() > 1e-9:
            raise MdlcError(f"redundant joint '{path}' does not fit: the orientations of its "
                            f"frames differ by more than a rotation about its axis",
                            self.span(path))
        return (kept, factor, c0)

    def _loop(self, a: int, b: int) -> list[str]:
        def up(g):
            out = []
            while g != self.ground:
                out.append(self.parent_joint[g])
                t = self.jinfo[self.parent_joint[g]]
                g = t["ga"] if t["gb"] == g else t["gb"]
            return out
        pa, pb = up(a), up(b)
        common = set(pa) & set(pb)
        return [t for t in pa if t not in common] + [t for t in pb if t not in common]

    # ------------------------------------------------------------ equations of motion
    def _equations(self) -> list[FlatEquation]:
        n = len(self.tree)
        q, qd = self.q, self.qd
        gvec = sp.Matrix([_num(x) for x in self.unit(self.world, "n")]) * \
            _num(self.par(self.world, "g"))
        M = sp.zeros(n, n)
        V = sp.Integer(0)
        for g in self.group_order:
            m, c, I = self.mass[g]
            if m == 0 and I == sp.zeros(3, 3):
                continue
            R, p = self.gpose[g]
            rc = p + R * c
            Jv = rc.jacobian(sp.Matrix(q)) if n else sp.zeros(3, 0)
            Jw = self.jw[g]
            Iw = R * I * R.T
            M += m * (Jv.T * Jv) + Jw.T * Iw * Jw
            V += -m * (gvec.T * rc)[0]
        # sin^2 + cos^2 = 1 of each joint angle, then collect
        trig = {sp.sin(x) ** 2: 1 - sp.cos(x) ** 2 for x in q}
        M = M.applyfunc(lambda e: sp.expand(sp.expand(e).subs(trig)))
        dM = [[[sp.diff(M[i, j], q[k]) for k in range(n)] for j in range(n)] for i in range(n)]
        h = []
        for i in range(n):
            hi = sp.diff(V, q[i])
            for j in range(n):
                for k in range(n):
                    coef = dM[i][j][k] - dM[j][k][i] / 2
                    if coef != 0:
                        hi += coef * qd[j] * qd[k]
            h.append(hi)
        T = sum((M[i, j] * qd[i] * qd[j] / 2 for i in range(n) for j in range(n)),
                sp.Integer(0))
        exprs = [M[i, j] for i in range(n) for j in range(n)] + h + [T, V]
        reps, reduced = sp.cse(exprs)
        names: dict[sp.Symbol, fx.Expr] = {}
        for k, (path, _, _) in enumerate(self.tree):
            j = self.jinfo[path]
            names[q[k]] = fx.Var(j["q"])
            names[qd[k]] = fx.Var(j["qd"])
        conv = _Converter(names)
        for sym, e in reps:
            names[sym] = conv(e)
        Mx = reduced[:n * n]
        hx = reduced[n * n:n * n + n]
        out: list[FlatEquation] = []
        for i, (path, _, _) in enumerate(self.tree):
            span = self.span(path) or Span("", 0, 0)
            lhs: fx.Expr = conv(hx[i])
            for jx, (pj, _, _) in enumerate(self.tree):
                mij = conv(Mx[i * n + jx])
                if mij != fx.ZERO:
                    lhs = fx.BinOp("+", lhs, fx.BinOp("*", mij, fx.Var(self.jinfo[pj]["qdd"])))
            rhs: fx.Expr = fx.Var(self.jinfo[path]["tau"])
            for r, (kept, s, _) in self.removed:
                if kept == path:
                    term = fx.Var(self.jinfo[r]["tau"])
                    rhs = fx.BinOp("+" if s > 0 else "-", rhs, term)
            out.append(FlatEquation(lhs, rhs, path, span))
        for r, (kept, s, c0) in self.removed:
            j, k = self.jinfo[r], self.jinfo[kept]
            span = self.span(r) or Span("", 0, 0)
            f = fx.Num(float(s))
            out.append(FlatEquation(fx.Var(j["q"]), fx.BinOp(
                "+", fx.BinOp("*", f, fx.Var(k["q"])), fx.Num(c0)), r, span))
            out.append(FlatEquation(fx.Var(j["qd"]), fx.BinOp("*", f, fx.Var(k["qd"])), r, span))
            out.append(FlatEquation(fx.Var(j["qdd"]), fx.BinOp("*", f, fx.Var(k["qdd"])), r, span))
            for name in (j["q"], j["qd"]):
                self.flat.variables[name].fixed = None  # not a state any more
        wspan = self.span(self.world) or Span("", 0, 0)
        out.append(FlatEquation(fx.Var(f"{self.world}.kineticEnergy"), conv(reduced[-2]),
                                self.world, wspan))
        out.append(FlatEquation(fx.Var(f"{self.world}.potentialEnergy"), conv(reduced[-1]),
                                self.world, wspan))
        return out

    def _dropped(self, e: FlatEquation) -> bool:
        """The removed joints' own w = der(phi), a = der(w): replaced by the kept joint's."""
        for r, _ in self.removed:
            j = self.jinfo[r]
            if e.origin == r and (
                    (e.lhs == fx.Var(j["qd"]) and e.rhs == fx.Var(j["q"], 1)) or
                    (e.lhs == fx.Var(j["qdd"]) and e.rhs == fx.Var(j["qd"], 1))):
                return True
        return False

    def _edge(self, e):
        """Joint drive edges: a kept joint is an across store (like an inertia), a removed
        one an across driver; an unconnected support flange is the fixed housing."""
        j = self.jinfo.get(e.component)
        if j is None or e.across != j["q"]:
            return e
        kind = ElementKind.ACROSS_DRIVER if e.component in dict(self.removed) else \
            ElementKind.ACROSS_STORE
        to = e.to_terminal
        if to != REFERENCE and not any(to in (c.a, c.b) for c in self.flat.connections) and \
                not any(fx.Var(f"{to}.{m}") in fx.variables(fx.sub(q.lhs, q.rhs))
                        for q in self.flat.equations for m in (e.domain.across, e.domain.through)
                        if q.origin != e.component):
            self.grounded.append(to)
            to = REFERENCE
        return replace(e, kind=kind, to_terminal=to)


def _close(a, b) -> bool:
    return (sp.Matrix(a[0]) - sp.Matrix(b[0])).evalf().norm() < 1e-9 and \
        (sp.Matrix(a[1]) - sp.Matrix(b[1])).evalf().norm() < 1e-9


class _Converter:
    """sympy expression -> flat expression (shared sub-expressions stay shared)."""

    def __init__(self, names: dict) -> None:
        self.names = names
        self.memo: dict = {}

    def __call__(self, e) -> fx.Expr:
        if e in self.memo:
            return self.memo[e]
        out = self._convert(e)
        self.memo[e] = out
        return out

    def _convert(self, e) -> fx.Expr:
        if e.is_Symbol:
            return self.names[e]
        if e.is_Number:
            return fx.Num(float(e))
        if e.is_Add:
            terms = [self(a) for a in e.args]
            out = terms[0]
            for t in terms[1:]:
                out = fx.BinOp("-", out, t.operand) if isinstance(t, fx.Neg) else \
                    fx.BinOp("+", out, t)
            return out
        if e.is_Mul:
            coeff, rest = e.as_coeff_Mul()
            if coeff == -1:
                return fx.Neg(self(rest))
            factors = [self(a) for a in e.args]
            out = factors[0]
            for f in factors[1:]:
                out = fx.BinOp("*", out, f)
            return out
        if e.is_Pow:
            base, ex = e.args
            if ex == -1:
                return fx.BinOp("/", fx.ONE, self(base))
            if ex == 2:
                b = self(base)
                return fx.BinOp("*", b, b)
            return fx.BinOp("^", self(base), self(ex))
        if isinstance(e, (sp.sin, sp.cos, sp.tan)):
            return fx.Call(type(e).__name__, (self(e.args[0]),))
        if isinstance(e, sp.sign):
            return fx.Call("sign", (self(e.args[0]),))
        raise MdlcError(f"multibody: cannot convert '{e}'")
