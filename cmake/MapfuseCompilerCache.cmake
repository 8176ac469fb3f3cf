# Use ccache when it is installed; its cache lives in the user's home, outside the clone.
find_program(MAPFUSE_CCACHE ccache)
if(MAPFUSE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${MAPFUSE_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${MAPFUSE_CCACHE})
endif()
