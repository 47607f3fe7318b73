// Build identity for provenance blocks.
// SPDX-License-Identifier: MIT
#pragma once

namespace idisim::io {

/// Short git revision of the source tree at build time ("-dirty" with uncommitted changes to
/// tracked files, "unknown" outside a git checkout). Regenerated at every build.
const char* GitRevision();

}  // namespace idisim::io
