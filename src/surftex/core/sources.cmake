list(APPEND SURFTEX_SOURCES
  src/surftex/core/atomic_file.cpp
)
