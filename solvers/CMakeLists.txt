add_library(ntsu_solvers
  src/integrator.cpp
  src/cvode_integrator.cpp
  src/gsl_integrator.cpp
  src/driver.cpp
)
add_library(ntsu::solvers ALIAS ntsu_solvers)
target_include_directories(ntsu_solvers PUBLIC include)
target_link_libraries(ntsu_solvers
  PUBLIC ntsu::errors
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared GSL::gsl ntsu_warnings)
