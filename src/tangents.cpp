// tangents: MikkTSpace. (Being written.)
#include "tangents.h"

namespace kiln {

std::vector<glm::vec4> mikktspace_tangents(const TangentInput& input) {
  return std::vector<glm::vec4>(input.indices.size(), glm::vec4(1, 0, 0, 1));
}

}  // namespace kiln
