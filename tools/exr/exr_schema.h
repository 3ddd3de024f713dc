// Names of the EXR parts' channel and `pcso/...` header attributes, shared by the exporter and
// the importer (docs/exr.md lists their types). Private to tools/exr.
#pragma once

namespace pcso::exr_schema {

constexpr const char* kChannel = "Y";

// Every part: the plane and the level it holds.
constexpr const char* kPlane = "pcso/plane";              // int
constexpr const char* kLevel = "pcso/level";              // int
constexpr const char* kNormal = "pcso/normal";            // v3f
constexpr const char* kAxisU = "pcso/axisU";              // v3f
constexpr const char* kAxisV = "pcso/axisV";              // v3f
constexpr const char* kCoveredArea = "pcso/coveredArea";  // float
constexpr const char* kOrigin = "pcso/origin";            // v2f (origin_u, origin_v)
constexpr const char* kTexelSize = "pcso/texelSize";      // float
constexpr const char* kBlurRadius = "pcso/blurRadius";    // float
constexpr const char* kSigma = "pcso/sigma";              // float
constexpr const char* kEncoding = "pcso/encoding";        // string: unorm8 unorm16 half float
constexpr const char* kPayloadChecksum = "pcso/payloadChecksum";  // string, 16 hex digits
// A bc4 level's payload (block map and blocks) as exported, in hexadecimal: import writes it
// back as it is where it still decodes to the part's texels (BC4 re-encoding may pick other
// endpoints for the same values). On coverage and depth parts.
constexpr const char* kBc4Payload = "pcso/bc4Payload";  // string, 2 hex digits a byte

// The first part (plane00.level0): the file-wide header and bake record.
constexpr const char* kFormatVersion = "pcso/formatVersion";            // v2i (major, minor)
constexpr const char* kPlaneCount = "pcso/planeCount";                  // int
constexpr const char* kLevelCount = "pcso/levelCount";                  // int
constexpr const char* kBboxMin = "pcso/bboxMin";                        // v3f
constexpr const char* kBboxMax = "pcso/bboxMax";                        // v3f
constexpr const char* kCenter = "pcso/center";                          // v3f
constexpr const char* kKernelRule = "pcso/kernelRule";                  // string: gauss_pow2
constexpr const char* kSigmaScale = "pcso/sigmaScale";                  // float
constexpr const char* kCoveringSimilarity = "pcso/coveringSimilarity";  // float
constexpr const char* kSourceName = "pcso/sourceName";                  // string
constexpr const char* kSourceHash = "pcso/sourceHash";            // string, 16 hex digits (XXH64)
constexpr const char* kTriangleCount = "pcso/triangleCount";      // string, decimal (64-bit)
constexpr const char* kDegenerateCount = "pcso/degenerateCount";  // string, decimal
constexpr const char* kSkippedPrimitives = "pcso/skippedPrimitives";    // int
constexpr const char* kSettingPlanes = "pcso/settingPlanes";            // int
constexpr const char* kSettingResolution = "pcso/settingResolution";    // int
constexpr const char* kSettingLevels = "pcso/settingLevels";            // int
constexpr const char* kSettingEncoding = "pcso/settingEncoding";        // string
constexpr const char* kSettingSupersample = "pcso/settingSupersample";  // int
constexpr const char* kToolVersion = "pcso/toolVersion";                // string

// Format 2.0 (parts nodeNNN.planePP.levelL): on every part, the node it belongs to and what
// its node record says; on the first part, the node count.
constexpr const char* kNode = "pcso/node";                            // int
constexpr const char* kNodeCount = "pcso/nodeCount";                  // int
constexpr const char* kNodeBboxMin = "pcso/nodeBboxMin";              // v3f
constexpr const char* kNodeBboxMax = "pcso/nodeBboxMax";              // v3f
constexpr const char* kNodeCenter = "pcso/nodeCenter";                // v3f
constexpr const char* kNodeFirstChild = "pcso/nodeFirstChild";        // int
constexpr const char* kNodeChildCount = "pcso/nodeChildCount";        // int
constexpr const char* kNodeLevelBegin = "pcso/nodeLevelBegin";        // int
constexpr const char* kNodeLevelEnd = "pcso/nodeLevelEnd";            // int
constexpr const char* kNodeCutoverRadius = "pcso/nodeCutoverRadius";  // float
constexpr const char* kNodeTriangleCount = "pcso/nodeTriangleCount";  // string, decimal

// Format 2.2 with depth: a part `nodeNNN.planePP.levelL.depth` beside each coverage part of a
// level with a depth channel, holding the stored texels d in kChannel and the depth they give
// in kDepthChannel; on it the node, plane and level it belongs to (kNode, kPlane, kLevel), the
// depth range and the depth payload's checksum; on the first part, the first level with depth.
constexpr const char* kDepthSuffix = ".depth";
constexpr const char* kDepthChannel = "Z";                        // FLOAT: z, length units
constexpr const char* kDepthRange = "pcso/depthRange";            // float
constexpr const char* kDepthLevelBegin = "pcso/depthLevelBegin";  // int

constexpr const char* kKernelGaussPow2 = "gauss_pow2";

}  // namespace pcso::exr_schema
