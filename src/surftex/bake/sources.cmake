# bake: texture maps of a surface signal in a UV layout (bake.cpp: plain C++, threaded), the
# closest-point locator and the atlas's chart flattening (CGAL: in the one CGAL unity unit).
list(APPEND SURFTEX_SOURCES src/surftex/bake/bake.cpp src/surftex/bake/atlas.cpp)
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/bake/closest_point_cgal.cpp src/surftex/bake/atlas_cgal.cpp)
