list(APPEND SURFTEX_SOURCES
  src/surftex/render/render.cpp
)
