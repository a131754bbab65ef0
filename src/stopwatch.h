// stopwatch: seconds of the steady clock since a point, the stages' timings in the report.
#pragma once

#include <chrono>

namespace kiln {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace kiln
