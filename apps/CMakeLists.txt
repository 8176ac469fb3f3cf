# The `mapfuse` program: thin, one file per sub-command (cmd_<name>.cpp defines
# mapfuse::cli::add_<name>_command). Commands are listed here once.
set(MAPFUSE_COMMANDS run validate describe render eval optimize bench simulate train-detector)
# The module each optional command or benchmark needs; it is left out when that module is not
# built (see MAPFUSE_MODULES).
set(needs_render render)
set(needs_eval eval)
set(needs_optimize graph)
set(needs_simulate sim)
set(needs_train_detector detection)
set(needs_bench_gicp registration)
set(needs_bench_pgo graph)
set(needs_bench_frontend registration)
set(needs_bench_detector detection)
set(needs_bench_codec net)
set(needs_bench_tsdf mapping)
function(mapfuse_command_available var key)
  set(${var} TRUE PARENT_SCOPE)
  if(DEFINED needs_${key} AND NOT TARGET mapfuse_${needs_${key}})
    set(${var} FALSE PARENT_SCOPE)
  endif()
endfunction()

set(command_sources)
set(command_list "")
foreach(cmd ${MAPFUSE_COMMANDS})
  string(REPLACE "-" "_" cmd_id ${cmd})
  mapfuse_command_available(ok ${cmd_id})
  if(cmd STREQUAL "validate")
    # defined in cmd_run.cpp next to `run`: both load a pipeline the same way
    string(APPEND command_list "MAPFUSE_COMMAND(${cmd_id})\n")
  elseif(ok AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mapfuse/cmd_${cmd_id}.cpp)
    list(APPEND command_sources mapfuse/cmd_${cmd_id}.cpp)
    string(APPEND command_list "MAPFUSE_COMMAND(${cmd_id})\n")
  endif()
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/commands.inc CONTENT "${command_list}")

# `mapfuse bench <name>`: one file per benchmark (bench_<name>.cpp defines
# mapfuse::cli::add_bench_<name>(CLI::App& bench, Context&)).
set(MAPFUSE_BENCHES gicp pgo frontend detector codec tsdf)
set(bench_list "")
foreach(b ${MAPFUSE_BENCHES})
  mapfuse_command_available(ok bench_${b})
  if(ok AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mapfuse/bench_${b}.cpp)
    list(APPEND command_sources mapfuse/bench_${b}.cpp)
    string(APPEND bench_list "MAPFUSE_BENCH(${b})\n")
  endif()
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/benches.inc CONTENT "${bench_list}")

add_executable(mapfuse mapfuse/main.cpp mapfuse/cli.cpp ${command_sources})
target_include_directories(mapfuse PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/mapfuse
  ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(mapfuse PRIVATE mapfuse::pipeline CLI11::CLI11)
target_compile_definitions(mapfuse PRIVATE MAPFUSE_VERSION="${PROJECT_VERSION}")
set_target_properties(mapfuse PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
mapfuse_target_warnings(mapfuse)
install(TARGETS mapfuse RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Every module reaches the program through mapfuse::pipeline; the commands below need a little more.
if(TARGET mapfuse_registration)
  # `mapfuse bench gicp` reads depth PNGs with OpenCV; Open3D only as an optional engine.
  target_link_libraries(mapfuse PRIVATE opencv_imgcodecs)
  if(TARGET mapfuse_bench_open3d)
    target_link_libraries(mapfuse PRIVATE mapfuse_bench_open3d)
    target_compile_definitions(mapfuse PRIVATE MAPFUSE_HAVE_OPEN3D_BENCH=1)
  endif()
endif()
if(TARGET mapfuse_sim)
  target_link_libraries(mapfuse PRIVATE mapfuse::sim)  # `mapfuse simulate`
endif()
if(TARGET mapfuse_bench_open3d_odometry)  # `mapfuse bench frontend`: Open3D RGB-D odometry engine
  target_link_libraries(mapfuse PRIVATE mapfuse_bench_open3d_odometry)
endif()
