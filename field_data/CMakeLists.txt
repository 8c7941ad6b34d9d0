# The shipped cards are embedded in the library at build time, so `ntsu simulate` runs on its
# built-in defaults from any directory; the files stay the source of truth. The defaults are the
# calibrated cards (calibrated/, what `ntsu fit` made); units/ and soils/ are the cards it starts from.
set(NTSU_EMBEDDED_CARDS "")
foreach(card units/reference_unit.toml soils/loam_ci012.toml soils/loam_ci018.toml soils/loam_ci025.toml
             calibrated/unit.toml calibrated/loam_ci012.toml calibrated/loam_ci018.toml calibrated/loam_ci025.toml
             reference/doe_design_paper.csv reference/doe_levels.csv
             dem/bond_scales.toml)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${card} text)
  string(MAKE_C_IDENTIFIER ${card} id)
  string(APPEND NTSU_EMBEDDED_CARDS "extern const char* const ${id} = R\"ntsu_card(${text})ntsu_card\";\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${card})
endforeach()
configure_file(src/embedded_cards.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_cards.cpp @ONLY)

# The one file reader and the one atomic writer (POSIX; no other dependencies), and the one CSV
# table reader, for every CSV input, on top of it: the response-surface library uses both, without
# the rest of field_data.
add_library(ntsu_files src/files.cpp)
add_library(ntsu::files ALIAS ntsu_files)
target_include_directories(ntsu_files PUBLIC include)
target_link_libraries(ntsu_files PUBLIC ntsu::errors PRIVATE ntsu_warnings)

add_library(ntsu_table src/table.cpp)
add_library(ntsu::table ALIAS ntsu_table)
target_include_directories(ntsu_table PUBLIC include)
target_link_libraries(ntsu_table PUBLIC ntsu::errors ntsu::files PRIVATE fmt::fmt ntsu_warnings)

add_library(ntsu_field_data
  src/toml_reader.cpp
  src/cards.cpp
  src/parameter_keys.cpp
  src/reference_data.cpp
  src/dem_params.cpp
  src/cone_target.cpp
  src/accelerometer.cpp
  src/bed_file.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_cards.cpp
)
add_library(ntsu::field_data ALIAS ntsu_field_data)
target_include_directories(ntsu_field_data PUBLIC include PRIVATE src)
target_link_libraries(ntsu_field_data
  PUBLIC ntsu::model ntsu::soil_surrogate ntsu::table ntsu::files nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus OpenSSL::Crypto fmt::fmt ntsu_warnings)
target_compile_definitions(ntsu_field_data PUBLIC NTSU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# the bed file's header records the version that wrote it
set_source_files_properties(src/bed_file.cpp PROPERTIES COMPILE_DEFINITIONS NTSU_VERSION="${PROJECT_VERSION}")
