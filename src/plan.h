// plan: the stages a request needs, each with the reason it runs or is skipped (ARCHITECTURE.md:
// nothing runs that no output needs).
#pragma once

#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

struct PlannedStage {
  std::string name;
  bool run = false;
  std::string reason;
};

std::vector<PlannedStage> plan_bake(const BakeRequest& request);

}  // namespace kiln
