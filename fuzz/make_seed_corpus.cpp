// Writes a seed corpus for fuzz_mesh_reader: every input mesh, and a tetrahedron, in each
// format (assimp's exporters for STL/PLY/GLB/OBJ, CGAL's writers for PLY with face colours and
// OFF). glTF seeds are left out: assimp writes their buffers to a separate .bin file, which a
// single fuzz input cannot carry. Usage: make_seed_corpus OUTDIR [mesh.obj ...]
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

bool convert(const std::string& input, const std::string& out_stem) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(input, 0);
  if (!scene) {
    std::fprintf(stderr, "make_seed_corpus: cannot read %s: %s\n", input.c_str(), importer.GetErrorString());
    return false;
  }
  Assimp::Exporter exporter;
  const std::pair<const char*, const char*> formats[] = {
      {"stl", "_ascii.stl"}, {"stlb", "_binary.stl"}, {"ply", "_ascii.ply"},
      {"plyb", "_binary.ply"}, {"glb2", ".glb"},       {"objnomtl", ".obj"}};
  bool ok = true;
  for (const auto& [id, suffix] : formats)
    ok &= exporter.Export(scene, id, out_stem + suffix) == AI_SUCCESS;

  // PLY with face colours and OFF, from the same triangles (one soup of all meshes).
  SurfaceMesh sm;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[k];
    std::vector<SurfaceMesh::Vertex_index> vs;
    for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      vs.push_back(sm.add_vertex(Kernel::Point_3(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z)));
    for (unsigned f = 0; f < mesh->mNumFaces; ++f)
      if (mesh->mFaces[f].mNumIndices == 3)
        sm.add_face(vs[mesh->mFaces[f].mIndices[0]], vs[mesh->mFaces[f].mIndices[1]], vs[mesh->mFaces[f].mIndices[2]]);
  }
  auto colour = sm.add_property_map<SurfaceMesh::Face_index, CGAL::IO::Color>("f:color").first;
  for (auto f : sm.faces()) colour[f] = CGAL::IO::Color(f.idx() % 256, 128, 255 - f.idx() % 256);
  ok &= CGAL::IO::write_PLY(out_stem + "_colours_ascii.ply", sm, CGAL::parameters::use_binary_mode(false));
  ok &= CGAL::IO::write_PLY(out_stem + "_colours_binary.ply", sm, CGAL::parameters::use_binary_mode(true));
  ok &= CGAL::IO::write_OFF(out_stem + ".off", sm);
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_seed_corpus OUTDIR [mesh.obj ...]\n");
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  const std::string tetra = (out / "tetra_src.obj").string();
  std::ofstream(tetra) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  bool ok = convert(tetra, (out / "tetra").string());
  for (int i = 2; i < argc; ++i)
    ok &= convert(argv[i], (out / std::filesystem::path(argv[i]).stem()).string());
  return ok ? 0 : 1;
}
