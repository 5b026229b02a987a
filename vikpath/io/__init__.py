"""Files in and out: maps (:mod:`.maps`: images, .npy/.npz, MovingAI, HDF5
stores, ROS maps through :mod:`.rosmap`), the HDF5 stores of maps, tasks and
P (:mod:`.store`), images (:mod:`.images`), renders (:mod:`.render`) and
strict JSON (:mod:`.strict_json`). Every reader validates what it reads and
names the file and the field in its errors; every writer writes atomically."""
