add_subdirectory(report)
add_executable(bumpless src/main.cc)
target_link_libraries(bumpless PRIVATE bumpless::core bumpless::optim bumpless::identification
  CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json bumpless_warnings)
target_compile_definitions(bumpless PRIVATE BUMPLESS_VERSION="${PROJECT_VERSION}")
