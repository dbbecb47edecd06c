// The guard table of a mode of the hybrid run (docs/model.md 9.1-9.2).
#include "core/hybrid/mode_system.h"

namespace sadfor::hybrid {

void add_guards(ModeSystem& s, const State& y) {
  s.n = 0;
  for (auto& row : s.pen_index) row.fill(-1);
  bool first_tooth[2] = {true, true};
  // Adds the Penetration guard of tooth j against arm surf (unless skip) and maps it.
  auto add_tooth = [&](Surface surf, int j, bool skip) {
    const int si = static_cast<int>(surf);
    if (first_tooth[si]) {
      s.pen_lo[si] = j;
      first_tooth[si] = false;
    }
    if (skip) return;
    const int before = s.n;
    s.add(GuardKind::Penetration, Crossing::Falling, 0, surf, j);
    const int off = j - s.pen_lo[si];
    if (s.n > before && off >= 0 && off < kSectorSlots) s.pen_index[si][off] = static_cast<signed char>(before);
  };
  const EscapementGeometry& E = s.m->esc;
  s.add(GuardKind::Arming, Crossing::Rising);
  for (int mesh = 1; mesh <= 2; ++mesh) {
    s.add(GuardKind::MeshHandOver, Crossing::Either, mesh);
    s.add(GuardKind::MeshPitch, Crossing::Either, mesh);
  }
  s.add(GuardKind::TrainStop, s.br.dir_train > 0 ? Crossing::Falling : Crossing::Rising);
  // Candidate teeth for contact: every tooth whose tip is in a sector around a working face.
  if (s.br.coupled) {
    s.add(GuardKind::FaceEnd, Crossing::Falling);
    if (!is_end_face(s.br.surface)) s.add(GuardKind::FaceFar, Crossing::Rising);
    s.add(GuardKind::Separation, Crossing::Falling);
    s.add(GuardKind::SlideFlip, Crossing::Either);
    s.add(GuardKind::LeverFlip, Crossing::Either);
    s.add(GuardKind::Wedge, Crossing::Falling);
    // Interference: any other tooth entering either face while this contact holds is a jam.
    for (Surface surf : {Surface::Entrance, Surface::Exit}) {
      double lo = 0, hi = 0;
      candidate_sector(surf, lo, hi);
      for_teeth_in(E, y[0], lo, hi, [&](int j) { add_tooth(surf, j, surf == arm_of(s.br.surface) && j == s.br.tooth); });
    }
  } else {
    if (s.br.dir_pallet != 0) s.add(GuardKind::PalletStop, s.br.dir_pallet > 0 ? Crossing::Falling : Crossing::Rising);
    for (Surface surf : {Surface::Entrance, Surface::Exit}) {
      double lo = 0, hi = 0;
      candidate_sector(surf, lo, hi);
      for_teeth_in(E, y[0], lo, hi, [&](int j) { add_tooth(surf, j, false); });
    }
    s.add(GuardKind::Refresh, Crossing::Rising);
  }
}

}  // namespace sadfor::hybrid
