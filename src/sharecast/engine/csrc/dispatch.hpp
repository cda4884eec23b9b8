// Value-type dispatch: one template instance per (arithmetic, value type, opacity type) of
// the closed set the Python boundary converts to (sharecast.engine.VALUE_DTYPES).
#pragma once
#include <stdexcept>

#include "engine.hpp"

#include "isa.hpp"

SC_ISA_BEGIN

template <class F>
auto with_value_type(DType t, F&& f) {
  switch (t) {
    case DType::u8: return f(uint8_t{});
    case DType::u16: return f(uint16_t{});
    case DType::i16: return f(int16_t{});
    case DType::i32: return f(int32_t{});
    case DType::i64: return f(int64_t{});
    case DType::f32: return f(float{});
    case DType::f64: return f(double{});
  }
  throw std::invalid_argument("unsupported value dtype");
}

template <class F>
auto with_alpha_type(bool u8, F&& f) {
  if (u8) return f(uint8_t{});
  return f(float{});
}

SC_ISA_END
