# net: gRPC services for robot↔robot and robot↔server, the durable server store, mutual TLS
# (DESIGN §6, docs/distributed.md). Needs protobuf + protoc, gRPC C++ (pkg-config grpc++) with
# grpc_cpp_plugin, SQLite 3 and OpenSSL; without them the module is skipped (so are serve, agent,
# certs and bench codec).
find_package(Protobuf QUIET)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(MAPFUSE_GRPCPP QUIET IMPORTED_TARGET grpc++)
endif()
find_program(MAPFUSE_GRPC_CPP_PLUGIN grpc_cpp_plugin)
find_package(SQLite3 QUIET)
find_package(OpenSSL QUIET)
set(net_missing)
foreach(what Protobuf_FOUND Protobuf_PROTOC_EXECUTABLE MAPFUSE_GRPCPP_FOUND MAPFUSE_GRPC_CPP_PLUGIN
        SQLite3_FOUND OPENSSL_FOUND)
  if(NOT ${what})
    list(APPEND net_missing ${what})
  endif()
endforeach()
if(net_missing)
  message(STATUS "mapfuse: module net skipped (missing: ${net_missing}; Debian: libgrpc++-dev "
    "protobuf-compiler-grpc libprotobuf-dev protobuf-compiler libsqlite3-dev libssl-dev)")
  return()
endif()

# Generated protobuf + gRPC code: a shared library of its own (built without our warnings), so
# the module and its tests share one copy of the descriptors.
set(proto ${CMAKE_CURRENT_SOURCE_DIR}/proto/mapfuse.proto)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${gen})
set(gen_sources ${gen}/mapfuse.pb.cc ${gen}/mapfuse.grpc.pb.cc)
add_custom_command(
  OUTPUT ${gen_sources} ${gen}/mapfuse.pb.h ${gen}/mapfuse.grpc.pb.h
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}/proto
          --cpp_out=${gen} --grpc_out=${gen}
          --plugin=protoc-gen-grpc=${MAPFUSE_GRPC_CPP_PLUGIN} ${proto}
  DEPENDS ${proto}
  COMMENT "protoc: mapfuse.proto")
add_library(mapfuse_net_proto ${gen_sources})
target_include_directories(mapfuse_net_proto SYSTEM PUBLIC $<BUILD_INTERFACE:${gen}>)
target_link_libraries(mapfuse_net_proto PUBLIC protobuf::libprotobuf PkgConfig::MAPFUSE_GRPCPP)
set_target_properties(mapfuse_net_proto PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
install(TARGETS mapfuse_net_proto EXPORT mapfuseTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})

mapfuse_add_module(NAME net
  SOURCES
    src/certs.cpp
    src/chunks.cpp
    src/convert.cpp
    src/credentials.cpp
    src/tls_check.cpp
    src/download.cpp
    src/grpc_transport.cpp
    src/log_entry.cpp
    src/log_sender.cpp
    src/map_server.cpp
    src/outbox.cpp
    src/store.cpp
  PUBLIC_DEPS mapfuse::core mapfuse::io mapfuse::fusion
  PRIVATE_DEPS mapfuse_net_proto SQLite::SQLite3 OpenSSL::SSL OpenSSL::Crypto
  TESTS
    test/convert_test.cpp
    test/store_test.cpp
    test/grpc_test.cpp
    test/load_test.cpp
    test/reconnect_test.cpp
    test/live_test.cpp
    test/tls_refusal_test.cpp
  TEST_DEPS mapfuse_net_proto SQLite::SQLite3 OpenSSL::Crypto mapfuse_fault_proxy)
if(TARGET mapfuse_net_tests)
  target_include_directories(mapfuse_net_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()

# Integration: `test/net/distributed.sh` starts `mapfuse serve` and agents on loopback ports
# picked at run time (needs the program, which needs the pipeline module; exit 77 = skipped).
if(MAPFUSE_BUILD_TESTS AND "pipeline" IN_LIST MAPFUSE_MODULES)
  add_test(NAME net.distributed_script
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/distributed.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  # Wall time 88-153 s in four ctest runs on the shared 2-core machine under load (load average
  # 11-22, other builds beside it; docs/distributed.md).
  set_tests_properties(net.distributed_script PROPERTIES LABELS "net;integration" TIMEOUT 900
    SKIP_RETURN_CODE 77)
  # The simulated rendezvous (renders its scene first, under xvfb-run when there is no display):
  # 195-316 s in the same four runs. Agent 2 is killed right after the server's crash, while it
  # waits for the server with its finished upload (AGENT_KILL_AT_CRASH): the restarted agent
  # sends it and runs again only to answer robot 1, on any machine (the kitchen test kills its
  # agent 8 s into the run, in the middle of it on a loaded machine).
  add_test(NAME net.distributed_sim
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/distributed.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/net/sim_rendezvous_short.yaml)
  set_tests_properties(net.distributed_sim PROPERTIES LABELS "net;integration;sim" TIMEOUT 1200
    SKIP_RETURN_CODE 77 ENVIRONMENT "AGENT_KILL_AT_CRASH=1")
  # The pipelines fuse live by default: the two tests above stream the robots' logs (server killed
  # mid-stream, agent 2 killed mid-run, both restarted; joint ATE within 2 mm of the embedded live
  # run). The batch upload keeps its own test; a robot killed for good still counts with what it
  # streamed.
  add_test(NAME net.distributed_batch
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/distributed.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(net.distributed_batch PROPERTIES LABELS "net;integration" TIMEOUT 900
    SKIP_RETURN_CODE 77 ENVIRONMENT "FUSION_MODE=batch")
  add_test(NAME net.distributed_robot_gone
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/distributed.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(net.distributed_robot_gone PROPERTIES LABELS "net;integration" TIMEOUT 900
    SKIP_RETURN_CODE 77
    ENVIRONMENT "KILL_FOR_GOOD=1;GONE_AFTER_S=10;PEER_WAIT_S=5;KILL_AT_ENTRIES=8")
  # Six robots, one server, six agents over loopback with mutual TLS (the six-robot hall's convoy,
  # test/net/sim_six_robots_short.yaml): the server is killed mid-stream and agent 3 mid-run, both
  # restarted; all six must end in one group, joint ATE within 2 mm of the embedded live run.
  add_test(NAME net.distributed_six
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/distributed.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/net/sim_six_robots_short.yaml)
  set_tests_properties(net.distributed_six PROPERTIES LABELS "net;integration;sim" TIMEOUT 1500
    SKIP_RETURN_CODE 77
    ENVIRONMENT "ROBOTS=6;KILL_ROBOT=3;KILL_AT_ENTRIES=10;SAME_GROUP=1;CRASH_AFTER=60")
  # `mapfuse bench live --transport grpc` (serve and agents as processes, mutual TLS) on the short
  # kitchen: it produces its figures (not checked against targets: that is the benchmark's).
  add_test(NAME bench.live_grpc_short
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/bench_live_grpc.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.live_grpc_short PROPERTIES LABELS "net;integration;bench" TIMEOUT 600
    SKIP_RETURN_CODE 77)
  # A server without a display whose pipeline lists snapshots (issue 27).
  add_test(NAME net.serve_without_display
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/serve_without_display.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(net.serve_without_display PROPERTIES LABELS "net;integration" TIMEOUT 600
    SKIP_RETURN_CODE 77)
  # A robot that arrives after the server took it as gone is fused in a second final round.
  add_test(NAME net.serve_robot_late
    COMMAND ${PROJECT_SOURCE_DIR}/test/net/serve_robot_late.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(net.serve_robot_late PROPERTIES LABELS "net;integration" TIMEOUT 300
    SKIP_RETURN_CODE 77)
  # It used to be flaky (2 of 3 clean-clone runs failed, agent 2 refused for 300 s by a
  # server that had fused and exited: the restarted agent's answer-only run sent its upload again;
  # docs/distributed.md, Reconnect.ARunOnlyToAnswerSendsNothingEvenItsOwnUploadAgain).
  # Both used to hang in a fresh-clone CI run on a loaded machine (docs/distributed.md,
  # "Two causes of hangs under load"): gRPC's connect timeout was 200 ms, and a restarted agent whose upload
  # was complete ran again and waited 300 s per request for a peer that had exited.
endif()
