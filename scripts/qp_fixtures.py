#!/usr/bin/env python3
"""Reference solutions of the recorded ID-CLF-QP instances, from solvers independent of Clarabel.

Reads shared/control/tests/fixtures/qp_instances.json (written by
`cargo test -p stance-tests --test it qp_record:: -- --ignored`) and, per instance of

    min ½xᵀPx + qᵀx   s.t.  A_eq x = b_eq,  A_ineq x ≤ b_ineq,  lower ≤ x ≤ upper (null: none)

1. solves it through cvxpy with OSQP (ADMM, a first-order method, with solution polishing —
   an active-set refinement — at eps 1e-10) and with HiGHS (its active-set QP solver): two
   algorithms unrelated to Clarabel's interior-point method;
2. takes the active set OSQP's polished solution shows (inequality / bound rows within
   1e-7 of their limit, scaled by the row) and solves the KKT system of that
   equality-constrained QP directly (numpy.linalg.solve, LAPACK):

       [P  Aᵀ_act] [x]   [−q   ]
       [A_act  0 ] [y] = [b_act]

   and CERTIFIES it as the optimum: primal feasibility of every row, the multipliers of the
   active inequality and bound rows ≥ 0, stationarity residual small. A convex QP's KKT
   point is its global minimum, so the certified x is the reference, exact to rounding;
3. checks that OSQP's and HiGHS's own solutions agree with it (objective to 1e-6 relative;
   x to 1e-3 relative of max|x|: both leave x loose along the nearly flat directions, see
   `solve_instance`) and stops with an error if anything fails.

Writes shared/control/tests/fixtures/qp_reference.json: per instance the reference x, the
objective ½xᵀPx + qᵀx, the active set, the certificate's numbers, and the OSQP and HiGHS
solutions; plus the versions used.

Regenerate (from the repository root):

    pip install cvxpy          # brings OSQP, HiGHS (highspy), SCS, Clarabel, numpy, scipy
    cargo test -p stance-tests --test it qp_record:: -- --ignored     # the instances (optional)
    python3 scripts/qp_fixtures.py

Versions used for the committed file: Python 3.11.7, cvxpy 1.9.4, osqp 1.1.3,
highspy 1.16.1, numpy 2.4.6, scipy 1.17.1.
"""

import argparse
import json
import sys

import cvxpy as cp
import numpy as np

ACTIVE_TOL = 1e-7  # relative slack below which a row counts as active
CERT_TOL = 1e-9  # relative KKT residuals of the certificate


def load(inst):
    n = inst["n"]
    P = np.array(inst["P"], dtype=float).reshape(n, n)
    q = np.array(inst["q"], dtype=float)
    Aeq = np.array(inst["A_eq"], dtype=float).reshape(-1, n)
    beq = np.array(inst["b_eq"], dtype=float)
    Ain = np.array(inst["A_ineq"], dtype=float).reshape(-1, n)
    bin_ = np.array(inst["b_ineq"], dtype=float)
    lo = inst["lower"]
    hi = inst["upper"]
    # All one-sided rows as G x ≤ h: general inequalities, then upper, then lower bounds.
    G, h, names = [], [], []
    for r in range(Ain.shape[0]):
        G.append(Ain[r])
        h.append(bin_[r])
        names.append(f"ineq{r}")
    for i in range(n):
        if hi[i] is not None:
            e = np.zeros(n)
            e[i] = 1.0
            G.append(e)
            h.append(hi[i])
            names.append(f"upper{i}")
    for i in range(n):
        if lo[i] is not None:
            e = np.zeros(n)
            e[i] = -1.0
            G.append(e)
            h.append(-lo[i])
            names.append(f"lower{i}")
    G = np.array(G).reshape(-1, n)
    h = np.array(h)
    if not np.allclose(P, P.T, rtol=0, atol=0):
        raise SystemExit("P is not symmetric")
    return P, q, Aeq, beq, G, h, names


def cvx_solve(P, q, Aeq, beq, G, h, solver, **opts):
    x = cp.Variable(len(q))
    cons = []
    if Aeq.shape[0]:
        cons.append(Aeq @ x == beq)
    if G.shape[0]:
        cons.append(G @ x <= h)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(x, cp.psd_wrap(P)) + q @ x), cons)
    prob.solve(solver=solver, **opts)
    if prob.status != cp.OPTIMAL:
        raise SystemExit(f"{solver}: status {prob.status}")
    return np.array(x.value)


def row_scale(G, h):
    return np.maximum(1.0, np.abs(h)) * np.maximum(1.0, np.linalg.norm(G, axis=1))


def kkt(P, q, Aeq, beq, G, h, active):
    """Solves the KKT system with the rows `active` of G held at equality."""
    n = len(q)
    A = np.vstack([Aeq, G[active]])
    b = np.concatenate([beq, h[active]])
    m = A.shape[0]
    K = np.block([[P, A.T], [A, np.zeros((m, m))]])
    sol = np.linalg.solve(K, np.concatenate([-q, b]))
    x, y = sol[:n], sol[n:]
    return x, y[: Aeq.shape[0]], y[Aeq.shape[0] :]


def certify(P, q, Aeq, beq, G, h, x, y_eq, y_act, active):
    """Relative KKT residuals: stationarity, equality, inequality, dual sign."""
    mu = np.zeros(G.shape[0])
    mu[active] = y_act
    grad = P @ x + q + Aeq.T @ y_eq + G.T @ mu
    scale_g = max(1.0, np.abs(q).max(), np.abs(P @ x).max())
    stat = np.abs(grad).max() / scale_g
    eq = np.abs(Aeq @ x - beq).max() / max(1.0, np.abs(beq).max()) if len(beq) else 0.0
    ineq = max(0.0, ((G @ x - h) / row_scale(G, h)).max()) if len(h) else 0.0
    dual = max(0.0, -(mu / max(1.0, np.abs(mu).max())).min()) if len(mu) else 0.0
    return {"stationarity": stat, "equality": eq, "inequality": ineq, "dual_sign": dual}


def solve_instance(inst):
    P, q, Aeq, beq, G, h, names = load(inst)
    x_osqp = cvx_solve(
        P, q, Aeq, beq, G, h, "OSQP",
        eps_abs=1e-10, eps_rel=1e-10, max_iter=400000, polish=True,
    )
    x_highs = cvx_solve(
        P, q, Aeq, beq, G, h, "HIGHS",
        primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10,
    )
    slack = (h - G @ x_osqp) / row_scale(G, h)
    active = np.flatnonzero(slack < ACTIVE_TOL)
    x, y_eq, y_act = kkt(P, q, Aeq, beq, G, h, active)
    cert = certify(P, q, Aeq, beq, G, h, x, y_eq, y_act, active)
    if max(cert.values()) > CERT_TOL:
        # Degenerate: a row at its limit with a zero multiplier. Drop rows with a wrong-sign
        # multiplier once and re-certify.
        keep = active[y_act >= 0.0]
        x, y_eq, y_act = kkt(P, q, Aeq, beq, G, h, keep)
        active = keep
        cert = certify(P, q, Aeq, beq, G, h, x, y_eq, y_act, active)
    if max(cert.values()) > CERT_TOL:
        raise SystemExit(f"cycle {inst['cycle']}: KKT certificate failed {cert}")
    xs = max(1.0, np.abs(x).max())
    obj = 0.5 * x @ P @ x + q @ x
    cross = {}
    # The objective is nearly flat along some feasible directions (curvature down to the
    # σ regularisations, 2e-8): there the objective pins x only loosely. HiGHS stops at its
    # dual tolerance (objective up to ~1e-8 relative above the optimum) and OSQP's polish
    # solves a regularised KKT system (δ = 1e-6); both then sit up to ~1e-4 relative away
    # from the exact KKT point along those directions while the objective agrees to
    # ≤ 1e-7. Hence: objective to 1e-6, x only to 1e-3 (a cross-check: the reference is
    # the certified KKT point, not their x).
    for name, xo, x_tol in (("OSQP", x_osqp, 1e-3), ("HIGHS", x_highs, 1e-3)):
        dx = np.abs(xo - x).max() / xs
        dobj = abs(0.5 * xo @ P @ xo + q @ xo - obj) / max(1.0, abs(obj))
        cross[name] = {"x_rel": float(dx), "objective_rel": float(dobj)}
        if dx > x_tol or dobj > 1e-6:
            raise SystemExit(f"cycle {inst['cycle']}: {name} differs from the KKT optimum {cross[name]}")
    return {
        "variant": inst["variant"],
        "cycle": inst["cycle"],
        "x": x.tolist(),
        "objective": float(obj),
        "active": [names[i] for i in active],
        "multipliers": {names[i]: float(v) for i, v in zip(active, y_act)},
        "certificate": {k: float(v) for k, v in cert.items()},
        "cross_check": cross,
        "osqp_x": x_osqp.tolist(),
        "highs_x": x_highs.tolist(),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instances", default="shared/control/tests/fixtures/qp_instances.json")
    ap.add_argument("--out", default="shared/control/tests/fixtures/qp_reference.json")
    args = ap.parse_args()
    with open(args.instances) as f:
        doc = json.load(f)
    out = [solve_instance(inst) for inst in doc["instances"]]
    from importlib.metadata import version

    import osqp
    import scipy

    ref = {
        "about": "Reference solutions of qp_instances.json (same order): x is the KKT solution "
        "on the active set OSQP (polished) identifies, certified optimal; osqp_x / highs_x "
        "are those solvers' own solutions. Written by scripts/qp_fixtures.py.",
        "regenerate": "python3 scripts/qp_fixtures.py",
        "versions": {
            "python": sys.version.split()[0],
            "cvxpy": cp.__version__,
            "osqp": osqp.__version__,
            "highspy": version("highspy"),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "settings": {
            "osqp": "eps_abs = eps_rel = 1e-10, polish, max_iter 400000",
            "highs": "primal and dual feasibility tolerances 1e-10",
            "active_tol": ACTIVE_TOL,
            "certificate_tol": CERT_TOL,
        },
        "instances": out,
    }
    with open(args.out, "w") as f:
        f.write("{\n")
        for k, v in ref.items():
            if k != "instances":
                f.write(f"  {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)},\n")
        f.write('  "instances": [\n')
        for i, inst in enumerate(out):
            sep = "," if i + 1 < len(out) else ""
            f.write(f"    {json.dumps(inst)}{sep}\n")
        f.write("  ]\n}\n")
    worst = max(max(o["certificate"].values()) for o in out)
    print(f"wrote {len(out)} reference solutions to {args.out}; worst KKT residual {worst:.1e}")


if __name__ == "__main__":
    main()
