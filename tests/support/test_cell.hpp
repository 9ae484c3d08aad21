#pragma once
// The cell id the link tests' controllers and hosts share (common/link/cell_id.hpp), and a
// second one for the tests of several cells on one group.
#include "common/link/cell_id.hpp"

namespace coweld::test {

inline link::CellId cell_named(const char* name) {
  link::CellId id;
  (void)link::CellId::parse(name, id);
  return id;
}

inline const link::CellId& test_cell() {
  static const link::CellId id = cell_named("test-cell");
  return id;
}

inline const link::CellId& other_cell() {
  static const link::CellId id = cell_named("other-cell");
  return id;
}

}  // namespace coweld::test
