# Tables and response surfaces: pure numerics on CSV tables (no simulation).
add_library(ntsu_rsm
  src/table.cpp
  src/rsm.cpp
)
add_library(ntsu::rsm ALIAS ntsu_rsm)
target_include_directories(ntsu_rsm PUBLIC include)
target_link_libraries(ntsu_rsm PUBLIC nlohmann_json::nlohmann_json PRIVATE GSL::gsl fmt::fmt ntsu_warnings)

find_package(Threads REQUIRED)
add_library(ntsu_studies
  src/metrics.cpp
  src/run.cpp
  src/outputs.cpp
  src/commands.cpp
  src/design.cpp
  src/sweep.cpp
  src/calibration.cpp
  src/field.cpp
  src/plot.cpp
  src/interrupt.cpp
  src/cone.cpp
)
add_library(ntsu::studies ALIAS ntsu_studies)
target_include_directories(ntsu_studies PUBLIC include)
target_link_libraries(ntsu_studies
  PUBLIC ntsu::model ntsu::solvers ntsu::soil_surrogate ntsu::field_data ntsu::rsm nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus Threads::Threads GSL::gsl ntsu_warnings)
target_compile_definitions(ntsu_studies PRIVATE NTSU_VERSION="${PROJECT_VERSION}")

# The thin command-line front end.
add_executable(ntsu cli/main.cpp)
target_link_libraries(ntsu PRIVATE ntsu::studies CLI11::CLI11 GSL::gsl ntsu_warnings)
target_compile_definitions(ntsu PRIVATE NTSU_VERSION="${PROJECT_VERSION}")
