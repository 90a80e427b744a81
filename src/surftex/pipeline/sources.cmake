list(APPEND SURFTEX_SOURCES
  src/surftex/pipeline/job.cpp
  src/surftex/pipeline/info.cpp
)
