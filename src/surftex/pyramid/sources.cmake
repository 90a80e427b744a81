list(APPEND SURFTEX_SOURCES
  src/surftex/pyramid/pyramid.cpp
)
