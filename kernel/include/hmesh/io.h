#pragma once
/// Mesh files: OBJ, OFF, PLY, X3D and STL. Loaders throw hmesh::IoError naming
/// the file, the line or byte offset, and the reason; they never read out of
/// bounds nor allocate far more than the file holds. Non-manifold content is
/// repaired by the builder and described in the optional BuildReport. Savers
/// write a temporary file next to the target and rename it into place.
#include <string>

#include "hmesh/build.h"
#include "hmesh/manifold.h"

namespace hmesh {

/// Load by extension (.obj .off .ply .x3d .stl, case-insensitive).
/// @throws IoError for an unknown extension or an unreadable/malformed file.
Manifold load(const std::string& path, BuildReport* report = nullptr);
Manifold obj_load(const std::string& path, BuildReport* report = nullptr);
Manifold off_load(const std::string& path, BuildReport* report = nullptr);
Manifold ply_load(const std::string& path, BuildReport* report = nullptr);
Manifold x3d_load(const std::string& path, BuildReport* report = nullptr);
/// ASCII or binary STL (detected from the content). Coincident corners are
/// welded by exact position.
Manifold stl_load(const std::string& path, BuildReport* report = nullptr);

/// Save by extension (.obj .off .ply .x3d .stl). PLY is binary little-endian.
/// @throws IoError for an unknown extension or a write failure.
void save(const std::string& path, const Manifold& m);
void obj_save(const std::string& path, const Manifold& m);
void off_save(const std::string& path, const Manifold& m);
void x3d_save(const std::string& path, const Manifold& m);
/// PLY, binary little-endian by default, ASCII when binary is false.
void ply_save(const std::string& path, const Manifold& m, bool binary = true);
/// STL, binary by default; polygons are fan-triangulated.
void stl_save(const std::string& path, const Manifold& m, bool binary = true);

}  // namespace hmesh
