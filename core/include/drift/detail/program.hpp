// Finding an external program (Xvfb, ffmpeg) the way a shell would.
#pragma once

#include <string>

namespace drift {

/// The first executable `name` in the directories of $PATH ("" when there is none).
std::string find_program(const std::string& name);

}  // namespace drift
