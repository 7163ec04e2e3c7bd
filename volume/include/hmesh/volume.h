#pragma once
/// Everything in the volume component.
#include "hmesh/isocontour.h"
#include "hmesh/vdb_grid.h"
