add_library(ntsu_soil_surrogate
  src/soil_card.cpp
  src/fft.cpp
  src/terrain.cpp
  src/surrogate_soil.cpp
  src/law_fit.cpp
  src/dem/params.cpp
  src/dem/engine.cpp
  src/dem/cone_test.cpp
  src/dem/bed.cpp
  src/dem/bond_calibration.cpp
  src/dem/vtk.cpp
  src/dem/shapes.cpp
  src/dem/dem_soil.cpp
)
add_library(ntsu::soil_surrogate ALIAS ntsu_soil_surrogate)
target_include_directories(ntsu_soil_surrogate PUBLIC include)
target_link_libraries(ntsu_soil_surrogate PUBLIC ntsu::model PRIVATE PkgConfig::FFTW3 OpenMP::OpenMP_CXX fmt::fmt ntsu_warnings)
set_source_files_properties(src/dem/engine.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
