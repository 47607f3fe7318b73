// Small shared types of the calibration (no Ceres headers, so that users of the public headers do
// not get glog's macros).
// SPDX-License-Identifier: MIT
#pragma once

namespace idisim::calibration {

/// How a free model parameter is stored in its parameter block: its file-unit value v
/// ("linear") or ln v ("log").
enum class Scale { kLinear, kLog };

}  // namespace idisim::calibration
