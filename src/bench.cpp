// bench: `kiln bench`, run time against error (filled in below).
#include "kiln/kiln.h"

namespace kiln {
std::expected<BenchResult, Error> run_bench(const BenchOptions&, const std::function<void(const BenchRow&)>&) {
  return std::unexpected(Error{ErrorCode::internal, "", "not built yet"});
}
}  // namespace kiln
