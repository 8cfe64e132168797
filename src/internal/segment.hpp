// The steps of the automatic segmentation (ThresholdMode::kAuto), shared by ExtractSilhouette
// (one view) and ExtractSilhouettes (the views together).
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::vision::detail {

/// 255 where a pixel's colour (32 levels per channel, give or take one) is rare on the image's
/// border band, else 0; opened by a 3 x 3 disc.
cv::Mat BorderModelForeground(const camera::View& view);

/// 255 where a pixel has a chromaticity of the border (of the linear radiance, the image taken
/// as gamma 2.2), darker than the border shows it: background in shadow (or an object of the
/// background's chromaticity in shade).
cv::Mat ShadowedBackground(const camera::View& view);

/// One view alone: GrabCut from the border model's estimate (the border band sure background),
/// at 1/shrink of the resolution and redrawn at full resolution.
cv::Mat SegmentOneView(const camera::View& view, const cv::Mat& initial, int shrink);

/// The views `which` of `views` segmented together (ThresholdMode::kAuto), into `silhouettes`
/// (the other views' entries must be ready: they take part in the carving). `finish` turns a
/// view's 0/255 mask into its silhouette (morphology, largest component, holes, statistics).
void SegmentViews(const camera::ViewSet& views, const std::vector<size_t>& which,
                  const SilhouetteOptions& options, std::vector<Silhouette>& silhouettes,
                  const std::function<Silhouette(size_t, const cv::Mat&)>& finish);

}  // namespace visgrasp::vision::detail
