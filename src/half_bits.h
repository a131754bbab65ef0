// half_bits: float -> IEEE half bits, rounding to nearest even, exactly as Imath::half(float) does for
// finite values (normal and subnormal); a NaN stays a NaN (F16C quiets it, so its payload bits may differ
// from Imath's). With F16C (every x86-64 CPU since 2012; checked at run time) it
// is one instruction: 48 M conversions cost 0.05 s instead of Imath's 0.14 s on the 2-core VMs.
#pragma once

#include <cstddef>
#include <cstdint>

namespace kiln {

std::uint16_t half_bits(float x);

// out[i * channels + c] = half_bits(in[i * stride + c]) for i < count, c < channels (stride in floats).
void half_bits(const float* in, std::size_t stride, std::size_t channels, std::size_t count, std::uint16_t* out);

}  // namespace kiln
