// surftex command-line tool: a thin layer that maps flags onto the library's options structs.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"surftex: grow a texture on a 3-D surface from a sample image"};
  app.set_version_flag("--version", std::string("surftex ") + SURFTEX_VERSION);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
