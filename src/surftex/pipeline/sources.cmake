list(APPEND SURFTEX_SOURCES
  src/surftex/pipeline/job.cpp
)
