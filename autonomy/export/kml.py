"""KML export for a quick look in Google Earth: one Placemark per confident animal."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from autonomy.export.sightings import RunRecord
from autonomy.outputs.manifest import utc_iso

KML_NAMESPACE = "http://www.opengis.net/kml/2.2"


def run_kml(run: RunRecord) -> str:
    """A KML 2.2 document; points are clamped to the ground (KML altitudes are MSL) and carry their data."""
    ET.register_namespace("", KML_NAMESPACE)
    ns = f"{{{KML_NAMESPACE}}}"
    root = ET.Element(f"{ns}kml")
    document = ET.SubElement(root, f"{ns}Document")
    ET.SubElement(document, f"{ns}name").text = f"WildLive run {run.run_id}"
    for animal in run.animals:
        track = animal.track
        placemark = ET.SubElement(document, f"{ns}Placemark", id=f"track-{track.track_id}")
        ET.SubElement(placemark, f"{ns}name").text = f"{track.species} {track.track_id}"
        ET.SubElement(placemark, f"{ns}description").text = (
            f"{track.species}, track {track.track_id}, seen {utc_iso(animal.recorded_at)}, "
            f"error about {track.error_m:.1f} m"
        )
        stamp = ET.SubElement(placemark, f"{ns}TimeStamp")
        ET.SubElement(stamp, f"{ns}when").text = utc_iso(animal.recorded_at)
        data = ET.SubElement(placemark, f"{ns}ExtendedData")
        fields = {
            "track_id": track.track_id,
            "species": track.species,
            "error_m": f"{track.error_m:.3f}",
            "alt_msl_m": f"{track.alt_amsl_m:.3f}",
            "source_frame": "" if animal.source_frame is None else animal.source_frame,
        }
        for name, value in fields.items():
            item = ET.SubElement(data, f"{ns}Data", name=name)
            ET.SubElement(item, f"{ns}value").text = str(value)
        point = ET.SubElement(placemark, f"{ns}Point")
        ET.SubElement(point, f"{ns}altitudeMode").text = "clampToGround"
        ET.SubElement(
            point, f"{ns}coordinates"
        ).text = f"{track.lon_deg:.8f},{track.lat_deg:.8f},{track.alt_amsl_m:.3f}"
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
