# The error hierarchy (header-only; the solvers use it without the model).
add_library(ntsu_errors INTERFACE)
add_library(ntsu::errors ALIAS ntsu_errors)
target_include_directories(ntsu_errors INTERFACE include)

add_library(ntsu_model
  src/unit_params.cpp
  src/contact_law.cpp
  src/row_unit.cpp
)
add_library(ntsu::model ALIAS ntsu_model)
target_include_directories(ntsu_model PUBLIC include)
target_link_libraries(ntsu_model PUBLIC ntsu::errors Eigen3::Eigen PRIVATE fmt::fmt ntsu_warnings)
