#!/usr/bin/python3
"""Lever ratio dpsi/dphi of the escapement for the candidate readings of the pallet drawing.

docs/model.md 2.7 explains the table this prints. For a tooth tip sliding on a straight face
fixed in the pallet, differentiating the contact condition gives psi' = A/D, with A and D the
moment arms of the contact normal about O_S and O_P (M7). The ratio therefore depends only on where
the face line lies at the contact, and each reading of Fig. 4 (where the face passes, from which
line alpha is measured, what psi is the angle of) is a different face line. For each reading the
script solves the contact condition numerically, checks psi' against A/D by finite differences,
and prints psi at PHID, the drop-off angles, psi and psi' over the paper's coupled ranges.

Usage: /usr/bin/python3 scripts/pallet_kinematics.py       (Table 1's pallet; numpy only)
"""
import numpy as np

A_MM, B_MM, C_MM = 5.656, 4.25, 3.332          # Table 1
LAMBDA, AL_EN, AL_EX, L_PRIME = 94.574, 42.7131, 30.2869, 2.30
FACE_MM = 1.6                                  # design.face_length_*_mm default
RAD = np.pi / 180


def e(x):
    return np.array([np.cos(x), np.sin(x)])


def rot(v, x):
    return np.array([np.cos(x) * v[0] - np.sin(x) * v[1], np.sin(x) * v[0] + np.cos(x) * v[1]])


def tip(phi_deg):
    """Tooth tip (M1): T = O_S + b e(phi), O_S = (a, 0)."""
    return np.array([A_MM, 0.0]) + B_MM * e(phi_deg * RAD)


class Face:
    """A straight face fixed in the pallet: a point q0 on it, its direction t0 (pallet frame, rad),
    the drop-off end r0 (g = 0) and the side sigma along which the face runs from r0."""

    def __init__(self, q0, t0_deg, r0, sigma):
        self.q0, self.t0, self.r0, self.sigma = np.asarray(q0), t0_deg * RAD, np.asarray(r0), sigma

    def f(self, phi, psi):
        return e(psi + self.t0 + np.pi / 2) @ (tip(phi) - rot(self.q0, psi))

    def solve(self, phi, guess):
        x = guess
        for _ in range(80):
            d = (self.f(phi, x + 1e-7) - self.f(phi, x - 1e-7)) / 2e-7
            step = self.f(phi, x) / d
            x -= np.clip(step, -0.2, 0.2)
            if abs(step) < 1e-14:
                break
        return x if abs(self.f(phi, x)) < 1e-10 else np.nan

    def state(self, phi, psi):
        """(A, D, g) in mm: the moment arms of the normal about O_S and O_P, the contact position."""
        th = psi + self.t0
        u = e(th)
        return B_MM * np.cos(phi * RAD - th), u @ tip(phi), self.sigma * (u @ (tip(phi) - rot(self.r0, psi)))


def track(face, phis, guess):
    """Rows (phi, psi deg, psi', g) along the constraint; psi' = A/D checked by finite differences."""
    rows = []
    for p in phis:
        x = face.solve(p, guess)
        if np.isnan(x):
            rows.append((p, np.nan, np.nan, np.nan))
            continue
        guess = x
        a_, d_, g = face.state(p, x)
        fd = (face.solve(p + 1e-4, x) - face.solve(p - 1e-4, x)) / (2e-4 * RAD)
        assert abs(a_ / d_) > 20 or abs(fd - a_ / d_) < 1e-5 * max(1.0, abs(a_ / d_))
        rows.append((p, x / RAD, a_ / d_, g))
    return np.array(rows)


def arm_tip_face(alpha, arm_deg, sigma, sign=1):
    """The face through the arm tip (radius c at the arm angle) inclined at alpha to the arm (M2)-(M3)."""
    q0 = C_MM * e(arm_deg * RAD)
    return Face(q0, arm_deg + sign * alpha, q0, sigma)


def centred_face(alpha, arm_deg, sigma):
    """Reading C3: c and psi refer to the face's centre; the face ends FACE_MM/2 beyond it."""
    q0 = C_MM * e(arm_deg * RAD)
    return Face(q0, arm_deg + alpha, q0 - sigma * 0.5 * FACE_MM * e((arm_deg + alpha) * RAD), sigma)


def contact_line_face(alpha, arm_deg, sigma, phi_first):
    """Reading C2: alpha is the face's angle to the line O_P -> first contact; the face passes the arm tip."""
    d = np.linalg.norm(tip(phi_first)) * np.sin(alpha * RAD)
    return arm_tip_face(np.arcsin(min(1.0, d / C_MM)) / RAD, arm_deg, sigma)


def crossing_face(alpha, arm_deg, sigma, psi_to_tip):
    """Reading C4: the face crosses the arm line at L' from the pivot, inclined at alpha to it; its
    tip (the drop-off end) lies at radius c. psi is the arm line's angle (C4a) or the tip's (C4b)."""
    q = L_PRIME * e(arm_deg * RAD)
    d = L_PRIME * np.sin(alpha * RAD)
    end = q + (np.sqrt(C_MM ** 2 - d ** 2) - L_PRIME * np.cos(alpha * RAD)) * e((arm_deg + alpha) * RAD)
    t0 = arm_deg + alpha
    if psi_to_tip:
        turn = np.arctan2(end[1], end[0]) / RAD - arm_deg
        q, end, t0 = rot(q, -turn * RAD), rot(end, -turn * RAD), t0 - turn
    return Face(q, t0, end, sigma)


def oriented(face, phi0, guess):
    """Flip sigma so that g > 0 at the first contact (the face runs from its drop end to the contact)."""
    x = face.solve(phi0, guess)
    if np.isfinite(x) and face.state(phi0, x)[2] < 0:
        face.sigma = -face.sigma
    return face


def drop(face, lo, hi, guess):
    rows = track(face, np.linspace(lo, hi, 1401), guess)
    for r0, r1 in zip(rows[:-1], rows[1:]):
        if np.isfinite(r0[3]) and np.isfinite(r1[3]) and r0[3] * r1[3] <= 0:
            return r0[0] - r0[3] * (r1[0] - r0[0]) / (r1[3] - r0[3])
    return np.nan


def summary(name, en, ex, en_guess=44.0, ex_guess=50.0):
    en, ex = oriented(en, 139.0, en_guess * RAD), oriented(ex, 212.0, ex_guess * RAD)
    first = track(en, [139.0], en_guess * RAD)[0]
    phi_d = drop(en, 125.0, 160.0, en_guess * RAD)
    ent = track(en, np.linspace(132.8, phi_d if np.isfinite(phi_d) else 146.8, 200), en_guess * RAD)
    phi_x = drop(ex, 200.0, 230.0, ex_guess * RAD)
    ext = track(ex, np.linspace(209.8, phi_x if np.isfinite(phi_x) else 216.8, 200), ex_guess * RAD)
    ent, ext = ent[np.isfinite(ent[:, 1])], ext[np.isfinite(ext[:, 1])]
    print(f"| {name} | {first[1]:.2f} | {first[3]:.3f} | {first[2]:.3f} | {phi_d:.2f} | "
          f"{ent[:, 1].min():.2f}-{ent[:, 1].max():.2f} | {ent[:, 2].min():.3f}-{ent[:, 2].max():.3f} | "
          f"{phi_x:.2f} | {ext[:, 2].min():.3f} to {ext[:, 2].max():.3f} |")


def paper_box(alpha):
    """psi' = A'1/D'1 from the paper's A'1 = b cos(phi - psi - alpha) alone: the face direction is
    psi + alpha, so D'1 = a cos(psi + alpha) + A'1, over phi 132.8-146.8 deg, psi 41-48 deg."""
    phi, psi = np.meshgrid(np.linspace(132.8, 146.8, 141), np.linspace(41.0, 48.0, 71))
    th = (psi + alpha) * RAD
    a1 = B_MM * np.cos(phi * RAD - th)
    ratio = a1 / (A_MM * np.cos(th) + a1)
    return ratio.min(), ratio.max()


def main():
    print("| reading | psi(139) | g(139) mm | psi'(139) | entrance drop phi | psi over 132.8-drop | "
          "psi' entrance | exit drop phi | psi' exit (209.8-drop) |")
    print("|---|---|---|---|---|---|---|---|---|")
    summary("C0 tip, alpha to arm", arm_tip_face(AL_EN, 0, +1), arm_tip_face(AL_EX, -LAMBDA, -1))
    summary("C0m alpha other side", arm_tip_face(AL_EN, 0, +1, -1), arm_tip_face(AL_EX, -LAMBDA, -1, -1))
    summary("C1 alpha to arm normal", arm_tip_face(90 - AL_EN, 0, +1), arm_tip_face(90 - AL_EX, -LAMBDA, -1))
    summary("C2 alpha to O_P-contact", contact_line_face(AL_EN, 0, +1, 139.0),
            contact_line_face(AL_EX, -LAMBDA, -1, 209.8))
    summary("C3 c, psi to face centre", centred_face(AL_EN, 0, +1), centred_face(AL_EX, -LAMBDA, -1))
    summary("C4a L' crossing, psi arm", crossing_face(AL_EN, 0, +1, False), crossing_face(AL_EX, -LAMBDA, -1, False),
            30.0, 60.0)
    summary("C4b L' crossing, psi tip", crossing_face(AL_EN, 0, +1, True), crossing_face(AL_EX, -LAMBDA, -1, True))
    summary("C6 d_en = L'", arm_tip_face(np.arcsin(L_PRIME / C_MM) / RAD, 0, +1), arm_tip_face(AL_EX, -LAMBDA, -1))
    summary("C8 alpha_en <-> alpha_ex", arm_tip_face(AL_EX, 0, +1), arm_tip_face(AL_EN, -LAMBDA, -1))
    summary("(fitted 30/22)", arm_tip_face(30.0, 0, +1), arm_tip_face(22.0, -LAMBDA, -1))
    for alpha in (AL_EN, AL_EX):
        lo, hi = paper_box(alpha)
        print(f"\npaper's A'1/D'1 over phi 132.8-146.8, psi 41-48 with alpha {alpha:.4f}: {lo:.3f}-{hi:.3f}")
    print("C4 is (M3) with alpha_eff = asin(L' sin(alpha)/c): entrance %.3f, exit %.3f deg"
          % tuple(np.arcsin(L_PRIME * np.sin(a * RAD) / C_MM) / RAD for a in (AL_EN, AL_EX)))


if __name__ == "__main__":
    main()
