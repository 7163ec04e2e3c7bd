#pragma once
/// Everything in the kernel component.
#include "hmesh/attributes.h"
#include "hmesh/build.h"
#include "hmesh/errors.h"
#include "hmesh/ids.h"
#include "hmesh/io.h"
#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/operations.h"
#include "hmesh/stitch.h"
#include "hmesh/threads.h"
