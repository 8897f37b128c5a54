// Elevation models under the simulated world (issue 13): sim.terrain.dem read with GDAL into the
// sim module's HeightGrid (sim/height_grid.h), which the landmark camera, the renderer, the map
// the matcher compares against and the trajectory share.
//
// The simulated world is flat-Earth, so the model is laid into N on its own projected grid: x_N
// along the grid's northing, y_N along its easting, N's origin (the flight's start) at
// sim.terrain.start_north_m / start_east_m from the model's centre, heights relative to the
// model's height there. Meridian convergence and the projection's scale factor are not applied:
// the simulated relief is the model's shape, not a georeferenced world (recorded flights are
// matched against georeferenced maps by map/geotiff_map.h).
#pragma once

#include <memory>
#include <string>

#include "vigil/pipeline/config.h"
#include "vigil/sim/height_grid.h"

namespace vigil {

/// Reads a one-band elevation model in a projected CRS with square pixels in metres. The grid's
/// nodes are the pixel centres. Throws InputError naming the file for a raster GDAL cannot open
/// or that has no georeferencing (GeoRaster), more than one band, a geographic CRS or
/// non-square pixels, more than 4096² pixels (the model is held in memory), a start outside the
/// model, and no-data cells (HeightGrid).
HeightGrid LoadTerrainGrid(const std::string& path, double start_north_m, double start_east_m);

/// When config.sim.terrain.dem is set: loads it (LoadTerrainGrid) into config.sim.terrain.grid
/// and config.images.render.terrain.grid. A relative path that does not exist from the working
/// directory is also looked for under `root` (the source tree, as the texture folder is:
/// render/ground_texture.h), and sim.terrain.dem becomes the path found. Throws InputError
/// (naming the keys) when a procedural relief is configured beside it
/// (images.render.terrain.relief_m), and what LoadTerrainGrid throws, prefixed with
/// "sim.terrain.dem: ".
void LoadTerrain(Config& config, const std::string& root = "");

}  // namespace vigil
