#ifndef BRECCIA_DRAG_NONE_HPP
#define BRECCIA_DRAG_NONE_HPP

/// The "off" drag law: no momentum exchange between fluid and particles.

#include "breccia/core/concepts.hpp"

namespace breccia::drag {

struct None {
  static constexpr bool enabled = false;
  [[nodiscard]] double coefficient(const DragInput& /*input*/) const noexcept { return 0.0; }
};

static_assert(DragLaw<None>);

}  // namespace breccia::drag

#endif  // BRECCIA_DRAG_NONE_HPP
