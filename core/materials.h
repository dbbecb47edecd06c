// Materials as data: per-part densities scale the variant-2 mass properties of paper Table 2.
#pragma once

#include <string>

#include "core/parameters.h"

namespace sadfor {

/// Mass properties of the four bodies in SI units (kg, kg*m^2, m); inertias about the pivots.
struct BodyMasses {
  double m1, I1, rcr;  ///< rotor: mass, inertia about its pivot, pivot to centre of mass
  double m2, I2;       ///< gear 2 with pinion 2 (centre of mass on the pivot)
  double m3, I3;       ///< escape wheel with pinion 3
  double mp, Ip, rcp;  ///< pallet: mass, inertia about its pivot, eccentricity
};

/// Density of a named material; throws std::invalid_argument for an unknown name (validated earlier).
double density_of(const MaterialSet& set, const std::string& name);
/// The fixed nominal density of a named material (Material::nominal_density_g_cm3); throws as density_of.
double nominal_density_of(const MaterialSet& set, const std::string& name);

/// The assignment of a variant ("V1", "V2", "V3").
const MaterialAssignment& assignment_of(const MaterialSet& set, const std::string& variant);

/// Scales Table 2's masses (measured for set.reference at the nominal densities) to the variant's
/// materials: m_part = m_table * rho_assigned / rho_nominal(reference material), so a density input
/// acts on its parts in every variant, the reference one included; the rotor keeps the fraction
/// set.rotor_fixed_fraction of its mass unscaled (detonator, pins). docs/model.md section 6.
BodyMasses resolve_masses(const TrainDesign& t, const MaterialSet& set, const std::string& variant);

}  // namespace sadfor
