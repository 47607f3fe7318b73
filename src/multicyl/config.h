// Multi-cylinder engine configuration (spec §5): cylinder phasing, per-cylinder overrides of the
// fuel system, and the intake and exhaust manifolds (SI).
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "core/units.h"

namespace idisim::multicyl {

/// A filling-and-emptying control volume between the cylinders and the ambient.
struct ManifoldParams {
  double volume_m3 = 2.0e-3;              ///< V [m³]
  double restriction_diameter_m = 40e-3;  ///< d of the restriction to the ambient [m]
  double restriction_cd = 0.8;            ///< its discharge coefficient [-]
  double wall_k = 300.0;                  ///< wall temperature [K]
  double heat_transfer_w_k = 0.0;         ///< (h A) of the wall [W/K]
  /// Effective area C_d π d²/4 [m²].
  double CdA() const {
    return restriction_cd * 0.25 * kPi * restriction_diameter_m * restriction_diameter_m;
  }
};

/// Values that may differ from cylinder to cylinder (a faulty injection system).
struct CylinderOverrides {
  double static_timing_rad = -38.0 * units::kRadPerDeg;  ///< static timing, 0 = TDC, < 0 before
  double delay_s = 1.5e-3;                               ///< injection delay [s]
  double fuel_delivery_factor = 1.0;                     ///< multiplies the pump delivery [-]
};

/// The multi-cylinder arrangement. Cylinder numbers are 1-based in the firing order and in all
/// file and output names; indices into `cylinders` are 0-based (cylinder 3 is index 2).
struct EngineConfig {
  std::vector<int> firing_order{1, 3, 4, 2};  ///< cylinder numbers in firing sequence
  std::vector<CylinderOverrides> cylinders;   ///< one per cylinder, by index
  ManifoldParams intake, exhaust;
  /// All cylinders assumed identical: only the first cylinder of the firing order is solved, the
  /// others repeat its last cycle phase-shifted by their firing interval (older models' practice).
  bool single_cylinder_philosophy = false;

  int CylinderCount() const { return static_cast<int>(cylinders.size()); }
  /// Firing TDC of cylinder `index` in the crank frame of the first cylinder of the firing
  /// order [rad], even firing: position in the order × 4π/n.
  double TdcOffset(int index) const {
    const int n = CylinderCount();
    for (int k = 0; k < n; ++k)
      if (firing_order[k] == index + 1) return 4.0 * kPi * k / n;
    return 0.0;
  }
  /// Index of the cylinder that fires first (the reference cylinder).
  int ReferenceCylinder() const { return firing_order.empty() ? 0 : firing_order[0] - 1; }
};

}  // namespace idisim::multicyl
