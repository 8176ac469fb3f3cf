# Use ccache when it is installed; its cache lives in the user's home, outside the clone.
# CCACHE_BASEDIR makes paths inside the source tree relative, so a fresh clone in another folder
# (as CI makes) hits the cache filled by earlier builds of the same code.
find_program(MAPFUSE_CCACHE ccache)
if(MAPFUSE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(launcher ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
    ${MAPFUSE_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${launcher})
endif()
