list(APPEND SURFTEX_SOURCES
  src/surftex/image/image.cpp
  src/surftex/image/raster.cpp
)
