# visgrasp view set: see docs/formats.md
format: visgrasp.views
version: 1
support_plane: [0, 0, 1, 0]
views:
  - name: view_000
    image: images/view_000.png
    mask: masks/view_000.png
    width: 32
    height: 24
    K: [27.712812921102039, 0, 15.5, 0, 27.712812921102039, 11.5, 0, 0, 1]
    distortion: [0, 0, 0, 0, 0]
    T_world_cam:
      translation: [0.15333635517265726, -0.0001208290524475298, 0.064817492681916972]
      rotation_xyzw: [-0.55835410048465262, -0.56091566155803463, 0.43319996410021339, 0.4312216485688779]
  - name: view_001
    image: images/view_001.png
    mask: masks/view_001.png
    width: 32
    height: 24
    K: [27.712812921102039, 0, 15.5, 0, 27.712812921102039, 11.5, 0, 0, 1]
    distortion: [0, 0, 0, 0, 0]
    T_world_cam:
      translation: [-0.060637023595801823, -0.0012140578246414356, 0.16942489146954576]
      rotation_xyzw: [-0.69611426186756553, 0.68997763731548489, -0.13965550935117327, 0.14089759805255803]
