# fusion: link-nodes, the transport robots talk through, and the server-side fuser (paper §III.C–D).
mapfuse_add_module(NAME fusion
  SOURCES
    src/body_carve.cpp
    src/builtins.cpp
    src/dense_refinement.cpp
    src/fuser.cpp
    src/keyframe_images.cpp
    src/link_consistency.cpp
    src/link_node_fuser.cpp
    src/link_verifier.cpp
    src/transport.cpp
  PUBLIC_DEPS mapfuse::core mapfuse::io mapfuse::codec mapfuse::graph
  TESTS
    test/body_carve_test.cpp
    test/dense_refinement_test.cpp
    test/keyframe_images_test.cpp
    test/link_consistency_test.cpp
    test/link_node_fuser_data_test.cpp
    test/link_node_fuser_test.cpp
    test/link_verifier_test.cpp
    test/transport_test.cpp)
