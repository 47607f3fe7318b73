// Multi-cylinder engine configuration (spec §5): cylinder phasing, per-cylinder overrides of the
// fuel system, and the intake and exhaust manifolds (SI).
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "core/document.h"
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

  /// The keys of a manifold in a multi-cylinder model file (io/document.h).
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Key("volume_L").Si(1e-3).Above(0).AtMost(1000).Doc("V, manifold volume [L]"),
             &volume_m3);
    a->Visit(Key("restriction_diameter_mm")
                 .Si(units::kMPerMm)
                 .Above(0)
                 .AtMost(1000)
                 .Doc("d, diameter of the restriction to the ambient (air cleaner, tail pipe) "
                      "[mm]"),
             &restriction_diameter_m);
    a->Visit(Key("restriction_cd").Above(0).AtMost(1).Doc("C_d of that restriction [-]"),
             &restriction_cd);
    a->Visit(Key("wall_K").Range(200, 1500).Doc("T_w, wall temperature [K]"), &wall_k);
    a->Visit(
        Key("heat_transfer_W_K").Range(0, 1e4).Doc("(h A), wall heat-transfer conductance [W/K]"),
        &heat_transfer_w_k);
  }
};

/// Values that may differ from cylinder to cylinder (a faulty injection system).
struct CylinderOverrides {
  double static_timing_rad = -38.0 * units::kRadPerDeg;  ///< static timing, 0 = TDC, < 0 before
  double delay_s = 1.5e-3;                               ///< injection delay [s]
  double fuel_delivery_factor = 1.0;                     ///< multiplies the pump delivery [-]

  /// The keys of an entry of /cylinders (io/document.h).
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Key("static_injection_deg_btdc")
                 .Si(-units::kRadPerDeg)
                 .Range(-60, 120)
                 .Doc("static injection timing of this cylinder, degrees before firing TDC "
                      "(negative: after) [deg]"),
             &static_timing_rad);
    a->Visit(Key("injection_delay_ms")
                 .Si(1e-3)
                 .Range(0, 20)
                 .Doc("injection delay of this cylinder [ms]"),
             &delay_s);
    a->Visit(Key("fuel_delivery_factor")
                 .Range(0, 2)
                 .Doc("multiplies the pump-map delivery of this cylinder (worn element, partly "
                      "blocked nozzle) [-]"),
             &fuel_delivery_factor);
  }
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

  /// The arrangement's keys of a multi-cylinder model file (io/document.h); that the firing
  /// order is a permutation of the cylinders is a rule the loader checks afterwards.
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Key("multi_cylinder/firing_order")
                 .AtLeast(1)
                 .Doc("cylinder numbers (1-based) in firing sequence, even firing every 720 deg/n; "
                      "a permutation of 1..n, n = entries of /cylinders"),
             &firing_order);
    a->Visit(Key("multi_cylinder/single_cylinder_philosophy")
                 .Doc("solve only the first cylinder of the firing order and repeat it "
                      "phase-shifted for the others"),
             &single_cylinder_philosophy);
    a->Visit(Key("manifolds/intake").Doc("intake manifold"), &intake);
    a->Visit(Key("manifolds/exhaust").Doc("exhaust manifold"), &exhaust);
    a->Visit(Key("cylinders").NonEmpty().Doc("one entry per cylinder, 1 to 16, by index"),
             &cylinders);
  }
};

}  // namespace idisim::multicyl
