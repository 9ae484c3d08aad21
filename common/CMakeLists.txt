# coweld_common: maths, models, formats and control laws that both programs link.
coweld_component(coweld_common common Eigen3::Eigen yaml-cpp PkgConfig::ZLIB_PC)
target_compile_definitions(coweld_common PUBLIC COWELD_DATA_DIR="${COWELD_DATA_DIR}")
